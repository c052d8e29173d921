# @package _global_
# Architecture: slots_inner_held_out_attention whose held-out sentences say as many words of each
# slot as their number allows (model.cover_words; mmlang.models.InnerHeldOutRouting): on
# V1-C1-O4-A4 its three held-out sentences say three actions, so a push is always among them.
# No slot's modality named, no dev leave-out read. At the learned model's rate.
defaults:
  - override /model: slots_inner_held_out
  - override /model/encoders/vision: spatial_attention

model:
  cover_words: true
  optimizer:
    lr: 3.0e-3

arch:
  name: slots_inner_covering_attention
