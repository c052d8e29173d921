# @package _global_
# Study grid: V2 C1 O9-X A4 with joints; all else is the default experiment's.
defaults:
  - override /data: v2_c1_o9_x_a4

experiment_name: v2_c1_o9_x_a4
