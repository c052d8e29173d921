# @package _global_
# The study's grid at the study's scale (experiment=study's settings: 5000/2500/2000 episodes,
# 398x224, frozen VGG-16 features, 100 epochs), otherwise as grid=small:
#   python train.py -m grid=study
# On a cluster see docs/grid.md, "Running it on a SLURM cluster" (datasets first, then the runs, through SLURM).
defaults:
  - small
  - /experiment/study
  - _self_

grid:
  scale: study
