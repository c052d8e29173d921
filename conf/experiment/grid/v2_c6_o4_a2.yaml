# @package _global_
# Study grid: V2 C6 O4 A2 with joints; all else is the default experiment's.
defaults:
  - override /data: v2_c6_o4_a2

experiment_name: v2_c6_o4_a2
