# @package _global_
# Study grid: V1 C1 O4-X A2 with joints; all else is the default experiment's.
defaults:
  - override /data: v1_c1_o4_a2

experiment_name: v1_c1_o4_a2
