# SlotModularNetwork whose L0 penalty charges each open gate by its modality's width (vision's
# 32 features cost 5.3x the joints' 6): a description-length prior that names no slot and no
# modality. Of two modalities that explain a slot equally well on the training data, the slot
# keeps the narrower; the gates are still learned. model=slots_mdl
defaults:
  - slots
  - _self_

gate_cost: width
