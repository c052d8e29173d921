# @package _global_
# Architecture: the study's fusion network with a causal Transformer core (cached for free-running).
defaults:
  - override /model/core: transformer

arch:
  name: transformer
