# @package _global_
# Architecture: the modular read-out, slot cores over learned hard-concrete modality gates.
defaults:
  - override /model: slots

arch:
  name: slots
