# @package _global_
# A routing candidate of comparison=dev_routing: every word slot reads the vision only (gates
# fixed; the timing core still reads everything).
routing:
  name: vision
model:
  prior: {action: [vision], colour: [vision], object: [vision]}
