# A modular read-out (mmlang.models.slots.SlotModularNetwork): a timing core says which word
# slot speaks; each slot (action, colour, object) has its own core over hard-concrete-gated
# modalities and learns which it reads (an L0 penalty closes the gates a slot can do without).
# Aimed at C1's action-object entanglement. model=slots; the named prior is model=slots_prior.
defaults:
  - encoders/vision: efficientnet_lite0   # first: the encoders' order is the core's input layout
  - common@_here_: learner
  - core@slot_core: lstm   # each slot's core and the timing core (model/core@model.slot_core=gru ...)
  - _self_

_target_: mmlang.models.SlotModularNetwork
always_read: [language]    # the previous word and the mask neurons: where the sentence is
slot_core:
  hidden_size: 128         # four cores of 128 (timing + 3 slots): about the LSTM's 256 in weights
gates:
  init_open: 0.9           # P(open) at the start: every slot first reads everything
  temperature: 0.667       # the concrete relaxation's (Louizos et al. 2018)
penalty_weight: 0.01       # per expected open gate, added to the per-frame cross-entropy
prior: {}                  # {slot: [encoders]} fixes that slot's gates; {} learns them all
