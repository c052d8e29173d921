# @package _global_
# The comparison's tuning redone by generalization on the dev leave-outs only (the protocol:
# docs/design.md, "Leave-outs"): every architecture that leads somewhere, the LSTM included, and
# the first one built to compose (modality_dropout), at Adam's learning rates 3e-4, 1e-3 and
# 3e-3, on seed 0 of the two failures the comparison is about
# (mmlang.data.conditions.DEV_TUNING_CONDITIONS) on both grid-wide dev leave-outs: 72 runs. Each
# architecture keeps the rate with the best mean generalization over the four (its YAML's on a
# tie; mmlang.reporting.tuning.build_dev_tuning_table, which refuses a test leave-out's run):
#   python train.py -m comparison=dev_tuning
#   python train.py -m comparison=dev_tuning arch=spatial_attention
# Runs write outputs/architectures/dev_tuning/small/<arch>/lr_<lr>/<leave_out>/<experiment>/seed_0/
# and copy their results.json to experiments/architectures/dev_tuning/small/.
defaults:
  - small
  - _self_

grid:
  run: ${arch.name}/lr_${model.optimizer.lr}/${leave_out.name}/${experiment_name}/seed_${seed}
  results_dir: ${paths.root_dir}/experiments/architectures/dev_tuning/${grid.scale}

hydra:
  run:
    dir: ${paths.root_dir}/outputs/architectures/dev_tuning/${grid.scale}/${grid.run}
  sweep:
    dir: ${paths.root_dir}/outputs/architectures/dev_tuning/${grid.scale}
  sweeper:
    params:
      arch: lstm,transformer,spatial_attention,slots_mdl,slots_prior_attention,modality_dropout
      experiment: ${mmlang.sweep:dev_tuning}
      leave_out: left_banana_ring,left_football_bottle
      seed: 0
      model.optimizer.lr: 3.0e-4,1.0e-3,3.0e-3
