# @package _global_
# The study's no-joints ablation: its network (arch=lstm) on the default condition, without the
# joint vector (spatial attention, the default architecture, needs the joints for its query).
defaults:
  - override /arch: lstm

experiment_name: ablation_no_joints
model:
  encoders:
    joints: null
