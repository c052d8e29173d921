# @package _global_
# A routing candidate of comparison=dev_routing: every word slot reads the joints only (gates
# fixed; the timing core still reads everything).
routing:
  name: joints
model:
  prior: {action: [joints], colour: [joints], object: [joints]}
