# @package _global_
# Study grid: V1 C1 O9-notX A4 without joints (no joint vector); all else is the default
# experiment's.
defaults:
  - override /data: v1_c1_o9_notx_a4

experiment_name: nojoints_v1_c1_o9_notx_a4
model:
  encoders:
    joints: null
