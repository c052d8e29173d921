# @package _global_
# Architecture: the modular read-out with learned gates charged by modality width (a description-length prior).
defaults:
  - override /model: slots_mdl

arch:
  name: slots_mdl
