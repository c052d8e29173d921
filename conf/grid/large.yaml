# @package _global_
# The grid at the study's episode counts (scale=large: 5000/2500 train/val, 1000 per test set,
# the small scale's 128x72 frames and frozen read-out): the experiments whose small-scale results
# differ from the study's (mmlang.data.conditions.LARGE_EXPERIMENTS, 9) x 3 seeds, resumable:
#   python train.py -m grid=large
#   python train.py -m grid=large experiment=grid/v1_c6_o4_a4 seed=0
# Runs write outputs/grid/large/<experiment>/seed_<k>/ and copy their results.json to
# experiments/results/large/ (committed), as grid=small.
defaults:
  - small
  - override /scale: large
  - _self_

grid:
  scale: large

hydra:
  sweeper:
    params:
      experiment: ${mmlang.sweep:large}
      seed: 0,1,2
