# @package _global_
# Architecture: the modular read-out with the named prior (action from joints; colour, object from vision).
defaults:
  - override /model: slots_prior

arch:
  name: slots_prior
