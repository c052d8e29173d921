# @package _global_
# The small grid made again at one commit, every run with its provenance (commit, machine, CPU
# kernels, feature format) in its results.json: a replication of grid=small's committed runs,
# most of which predate those records, on the machine it runs on (experiments/reruns/):
#   python train.py -m grid=small_rerun
#   python train.py -m grid=small_rerun experiment=grid/v1_c1_o4_a4 seed=0
# Runs write outputs/grid/small_rerun/<experiment>/seed_<k>/ and copy their results.json to
# experiments/reruns/small_grid/<experiment>/seed_<k>/ (committed). Same datasets as grid=small.
defaults:
  - small
  - _self_

grid:
  results_dir: ${paths.root_dir}/experiments/reruns/small_grid

hydra:
  run:
    dir: ${paths.root_dir}/outputs/grid/small_rerun/${grid.run}
  sweep:
    dir: ${paths.root_dir}/outputs/grid/small_rerun
