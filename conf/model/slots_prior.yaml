# SlotModularNetwork with a named prior (hand-built knowledge, reported as such): the action
# slot reads the joints only, the colour and object slots the vision only. The timing core
# still reads everything. model=slots_prior
defaults:
  - slots
  - _self_

prior:
  action: [joints]
  colour: [vision]
  object: [vision]
