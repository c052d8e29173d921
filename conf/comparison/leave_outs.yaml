# @package _global_
# The comparison re-judged on test leave-outs (read only for the report): the architectures that
# lead somewhere on the comparison's six conditions, seed 0, on the grid-wide test leave-outs
# other than the study's (whose runs are comparison=small's); the LSTM's are grid=leave_outs's.
# Each architecture runs at the learning rate the dev tuning kept (comparison=dev_tuning):
#   python train.py -m comparison=leave_outs arch=spatial_attention model.optimizer.lr=<kept>
# and on drawn test leave-outs of the two V1 conditions with a compositional failure:
#   python train.py -m comparison=leave_outs 'experiment=grid/v1_c1_o4_a4,grid/v1_c6_o4_a4' \
#       leave_out=drawn leave_out.seed=100,101,102 arch=<arch> model.optimizer.lr=<kept>
# Runs write outputs/architectures/leave_outs/small/<arch>/lr_<lr>/<leave_out>/<experiment>/seed_0/
# and copy their results.json to experiments/architectures/leave_outs/small/.
defaults:
  - small
  - _self_

grid:
  run: ${arch.name}/lr_${model.optimizer.lr}/${leave_out.name}/${experiment_name}/seed_${seed}
  results_dir: ${paths.root_dir}/experiments/architectures/leave_outs/${grid.scale}

hydra:
  run:
    dir: ${paths.root_dir}/outputs/architectures/leave_outs/${grid.scale}/${grid.run}
  sweep:
    dir: ${paths.root_dir}/outputs/architectures/leave_outs/${grid.scale}
  sweeper:
    params:
      arch: transformer,spatial_attention,slots_mdl,slots_prior_attention
      experiment: ${mmlang.sweep:comparison}
      leave_out: left_banana_bottle,left_football_ring,left_bottle_ring
      seed: 0
