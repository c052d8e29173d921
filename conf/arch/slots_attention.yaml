# @package _global_
# Architecture: the modular read-out with learned gates (slots) whose vision is spatial
# attention's read-out: slots_prior_attention with every gate learned instead of named.
defaults:
  - override /model: slots
  - override /model/encoders/vision: spatial_attention

arch:
  name: slots_attention
