# @package _global_
# The default experiment's architecture: spatial attention (joint-queried attention over the
# frozen features' grid cells, feeding the study's LSTM) at the learning rate its tuning kept,
# 3e-3. It won the comparison's rule: equal to the study's LSTM on validation on the four V1
# conditions, above it on both V2 ones (experiments/architectures/README.md, "The default
# experiment"). The study's network is one override away: arch=lstm.
defaults:
  - spatial_attention

model:
  optimizer:
    lr: 3.0e-3
