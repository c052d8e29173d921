# @package _global_
# The small grid on the five grid-wide leave-outs other than the study's (conf/leave_out/,
# mmlang.data.leave_outs.GRID_LEAVE_OUTS), one seed each: 30 experiments x 5 leave-outs,
# condition-major (a condition's five leave-outs one after another), resumable like grid=small:
#   python train.py -m grid=leave_outs
#   python train.py -m grid=leave_outs experiment=grid/v1_c1_o4_a4 leave_out=left_bottle_ring
# Every leave-out has its own training, validation and test splits (at 128x72 about 0.6 GB of
# pixels per condition, 60 GB for the grid): they keep no pixels, only their features
# (data.keep_pixels=false; tools/pixels.py action=restore renders them back). Runs write
# outputs/grid/small/<leave_out>/<experiment>/seed_0/ and copy their results.json to
# experiments/results/small_leave_outs/<leave_out>/ (committed); the study's leave-out is
# grid=small's own runs (experiments/results/small/).
defaults:
  - small
  - _self_

data:
  keep_pixels: false

grid:
  run: ${leave_out.name}/${experiment_name}/seed_${seed}
  results_dir: ${paths.root_dir}/experiments/results/small_leave_outs

hydra:
  sweeper:
    params:
      experiment: ${mmlang.sweep:grid}
      leave_out: left_banana_bottle,left_banana_ring,left_football_bottle,left_football_ring,left_bottle_ring
      seed: 0
