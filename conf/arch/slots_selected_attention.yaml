# @package _global_
# Architecture: slots_attention with the routing *selected* on the dev leave-outs by the routing
# search (comparison=dev_routing; experiments/architectures/tables/dev_routing/): each word slot
# reads the modalities its own word generalized best from there, at the search's learning rate.
# Not named by hand: tests/test_routing.py checks this prior and rate against the committed
# search. (The search selected the named prior of slots_prior_attention.)
defaults:
  - slots_attention
  - _self_

model:
  prior: {action: [joints], colour: [vision], object: [vision]}
  optimizer:
    lr: 3.0e-3

arch:
  name: slots_selected_attention
