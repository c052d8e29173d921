# @package _global_
# Architecture: slots_inner_held_out_attention that, once its routes are chosen, starts its
# training again from its initial parameters through the kept routes (model.restart;
# mmlang.models.InnerHeldOutRouting): 15 epochs find the routes, then the 30 epochs every other
# architecture trains for. No slot's modality named, no dev leave-out read. At the learned
# model's rate.
defaults:
  - override /model: slots_inner_held_out
  - override /model/encoders/vision: spatial_attention

model:
  restart: true
  route_fraction: 0.3333   # of trainer.max_epochs, rounded up: 15 of 45
  optimizer:
    lr: 3.0e-3

trainer:
  max_epochs: 45

arch:
  name: slots_inner_held_out_restart_attention
