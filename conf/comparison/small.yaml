# @package _global_
# Architectures compared on the conditions where the study's LSTM fails, at the small grid's
# scale and data (experiments/architectures/README.md). Resumable like the grid:
#   python train.py -m comparison=small
#   python train.py -m comparison=small arch=slots_prior 'experiment=grid/v1_c1_o4_a4' seed=0
# Each run writes outputs/architectures/small/<arch>/<experiment>/seed_<k>/ and copies its
# results.json to experiments/architectures/results/small/<arch>/<experiment>/seed_<k>/. The
# baseline (arch=lstm) is the grid's own runs of these conditions, the same config.
defaults:
  - /grid/small
  - _self_

grid:
  run: ${arch.name}/${experiment_name}/seed_${seed}
  results_dir: ${paths.root_dir}/experiments/architectures/results/${grid.scale}

hydra:
  run:
    dir: ${paths.root_dir}/outputs/architectures/${grid.scale}/${grid.run}
  sweep:
    dir: ${paths.root_dir}/outputs/architectures/${grid.scale}
    subdir: ${grid.run}
  sweeper:
    # Architecture-major, then condition, then seed: an architecture's runs finish together.
    # The conditions: mmlang.data.conditions.COMPARISON_CONDITIONS, in that order; the
    # architectures: every conf/arch/ YAML but the baseline (mmlang.architectures).
    params:
      arch: ${mmlang.architectures:compared}
      experiment: ${mmlang.sweep:comparison}
      seed: 0,1,2
