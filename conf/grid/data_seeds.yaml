# @package _global_
# Variance the training seeds do not show: the default condition (V1-C6-O4-A4, the study's
# network at the small scale) trained on three draws of its training and validation episodes
# (data.seed 0, 1, 2) x three training seeds, every run evaluated on three draws of each test set
# (test seeds 0, 1, 2; the grid's own sets are draw 0). make_table.py --variance splits the spread
# of each test accuracy into the three sources:
#   python train.py -m grid=data_seeds
# Runs write outputs/grid/small/v1_c6_o4_a4/data_<d>/seed_<k>/ and copy their results.json to
# experiments/results/small_data_seeds/ (committed).
defaults:
  - small
  - _self_

grid:
  run: ${experiment_name}/data_${data.seed}/seed_${seed}
  results_dir: ${paths.root_dir}/experiments/results/small_data_seeds

data:
  test_seed: 0
  more_test_seeds: [1, 2]

hydra:
  sweeper:
    params:
      experiment: grid/v1_c6_o4_a4
      data.seed: 0,1,2
      seed: 0,1,2
