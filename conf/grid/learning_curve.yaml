# @package _global_
# The learning curve at the large scale: three of grid=large's experiments
# (mmlang.data.conditions.LEARNING_CURVE_CONDITIONS) trained on the first 480, 1000 and 2500
# episodes of their 5000-episode training split (data.train_first; the 5000 point is grid=large's
# own run), every size with the same 30 epochs of 5000 draws and the same validation and test
# sets; 3 conditions x 3 sizes x 3 seeds:
#   python train.py -m grid=learning_curve
# Runs write outputs/grid/large/<experiment>/train_<n>/seed_<k>/ and copy their results.json to
# experiments/results/large_learning_curve/ (committed).
defaults:
  - large
  - _self_

grid:
  run: ${experiment_name}/train_${data.train_first}/seed_${seed}
  results_dir: ${paths.root_dir}/experiments/results/large_learning_curve

hydra:
  sweeper:
    params:
      experiment: ${mmlang.sweep:learning_curve}
      data.train_first: 480,1000,2500
      seed: 0,1,2
