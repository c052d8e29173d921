# @package _global_
# The no-joints ablation of the default experiment: the network gets no joint vector.
experiment_name: ablation_no_joints
model:
  encoders:
    joints: null
