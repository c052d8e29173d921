# @package _global_
# A minutes-long smoke run on any machine: few tiny episodes, few epochs. Not a result.
defaults:
  - override /scale: tiny
  - override /logger: csv

experiment_name: tiny
trainer:
  max_epochs: 3
