# @package _global_
# Study grid: V1 C6 O4 A4 with joints; all else is the default experiment's.
defaults:
  - override /data: v1_c6_o4_a4

experiment_name: v1_c6_o4_a4
