# @package _global_
# Architecture: the covering draw (slots_inner_covering_attention: the held-out sentences say as
# many words of each slot as they can) with the restart (slots_inner_held_out_restart_attention:
# 15 route epochs, then the 30 epochs every other architecture trains for, from the initial
# parameters through the kept routes); mmlang.models.InnerHeldOutRouting. No slot's modality
# named, no dev leave-out read. At the learned model's rate.
defaults:
  - override /model: slots_inner_held_out
  - override /model/encoders/vision: spatial_attention

model:
  cover_words: true
  restart: true
  route_fraction: 0.3333   # of trainer.max_epochs, rounded up: 15 of 45
  optimizer:
    lr: 3.0e-3

trainer:
  max_epochs: 45

arch:
  name: slots_inner_covering_restart_attention
