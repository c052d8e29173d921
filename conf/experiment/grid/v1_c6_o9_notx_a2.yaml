# @package _global_
# Study grid: V1 C6 O9-notX A2 with joints; all else is the default experiment's.
defaults:
  - override /data: v1_c6_o9_notx_a2

experiment_name: v1_c6_o9_notx_a2
