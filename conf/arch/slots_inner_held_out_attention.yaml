# @package _global_
# Architecture: the modular read-out over spatial attention's vision (slots_attention) whose
# routes are chosen on held-out sentences of its own training set instead of learned gates
# (model=slots_inner_held_out): no slot's modality named, no dev leave-out read. At
# slots_prior_attention's validation-kept learning rate.
defaults:
  - override /model: slots_inner_held_out
  - override /model/encoders/vision: spatial_attention

model:
  optimizer:
    lr: 3.0e-3

arch:
  name: slots_inner_held_out_attention
