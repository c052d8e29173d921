# @package _global_
# The comparison's tuning budget, the same for every architecture: two trials beside its YAML's
# setting (Adam's learning rate 1e-3), lr 3e-4 and 3e-3, on seed 0 of the two conditions whose
# validation is not at the ceiling (mmlang.data.conditions.TUNING_CONDITIONS). Each architecture
# keeps the learning rate with the best mean validation sentence accuracy over the two (its
# default on a tie); no test set is read (experiments/architectures/README.md, "Tuning").
#   python train.py -m comparison=tuning
#   python train.py -m comparison=tuning arch=gru
# Runs write outputs/architectures/tuning/small/<arch>/lr_<lr>/<experiment>/seed_0/ and copy
# their results.json to experiments/architectures/tuning/small/; the lr 1e-3 trial is the
# comparison's own seed-0 run.
defaults:
  - small
  - _self_

grid:
  run: ${arch.name}/lr_${model.optimizer.lr}/${experiment_name}/seed_${seed}
  results_dir: ${paths.root_dir}/experiments/architectures/tuning/${grid.scale}

hydra:
  run:
    dir: ${paths.root_dir}/outputs/architectures/tuning/${grid.scale}/${grid.run}
  sweep:
    dir: ${paths.root_dir}/outputs/architectures/tuning/${grid.scale}
  sweeper:
    params:
      arch: ${mmlang.architectures:all}
      experiment: ${mmlang.sweep:tuning}
      seed: 0
      model.optimizer.lr: 3.0e-4,3.0e-3
