# @package _global_
# Architecture: slots_prior (action from the joints; colour, object from vision) whose vision is
# spatial_attention's read-out, attention over the grid cells queried by the joints: the C1 fix
# of the prior and the V2 binding of the attention in one network.
defaults:
  - override /model: slots_prior
  - override /model/encoders/vision: spatial_attention

arch:
  name: slots_prior_attention
