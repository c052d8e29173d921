# @package _global_
# Architecture: the study's fusion network reading the image through joint-queried attention over its grid cells.
defaults:
  - override /model/encoders/vision: spatial_attention

arch:
  name: spatial_attention
