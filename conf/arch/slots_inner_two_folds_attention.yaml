# @package _global_
# Architecture: slots_inner_held_out_restart_attention whose routes are chosen on every training
# sentence, not a quarter of them (model.folds=2; mmlang.models.InnerHeldOutRouting): the
# sentences are dealt into two halves (each half's words heard in the other), two rounds of 10
# route epochs from the initial parameters each hold one half out and score it, each slot keeps
# the route its words are most likely under over both, and the network trains again for the 30
# epochs every other architecture trains for. No slot's modality named, no dev leave-out read.
defaults:
  - override /model: slots_inner_held_out
  - override /model/encoders/vision: spatial_attention

model:
  restart: true
  folds: 2
  route_fraction: 0.4      # of trainer.max_epochs, in two rounds (each rounded up): 2 x 10 of 50
  optimizer:
    lr: 3.0e-3

trainer:
  max_epochs: 50

arch:
  name: slots_inner_two_folds_attention
