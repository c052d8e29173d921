# @package _global_
# Study grid: V1 C1 O9-notX A2 without joints (no joint vector); all else is the default
# experiment's.
defaults:
  - override /data: v1_c1_o9_notx_a2

experiment_name: nojoints_v1_c1_o9_notx_a2
model:
  encoders:
    joints: null
