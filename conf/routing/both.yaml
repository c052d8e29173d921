# @package _global_
# A routing candidate of comparison=dev_routing: every word slot reads vision and the joints
# (gates fixed open): the unrestricted route, kept on a tie.
routing:
  name: both
model:
  prior: {action: [vision, joints], colour: [vision, joints], object: [vision, joints]}
