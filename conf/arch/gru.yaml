# @package _global_
# Architecture: the study's fusion network with a GRU core.
defaults:
  - override /model/core: gru

arch:
  name: gru
