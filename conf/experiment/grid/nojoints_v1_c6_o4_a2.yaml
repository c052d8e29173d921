# @package _global_
# Study grid: V1 C6 O4 A2 without joints (no joint vector); all else is the default
# experiment's.
defaults:
  - override /data: v1_c6_o4_a2

experiment_name: nojoints_v1_c6_o4_a2
model:
  encoders:
    joints: null
