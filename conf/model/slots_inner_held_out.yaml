# SlotModularNetwork whose gates learn from held-out sentences of its own training set
# (mmlang.models.InnerHeldOutRouting): in the first half of the epochs the cores learn on the
# other sentences with each slot's route drawn at random, the gates on the held-out ones; then
# each slot keeps its most probable route. No slot's modality is named. model=slots_inner_held_out
defaults:
  - slots
  - _self_

_target_: mmlang.models.InnerHeldOutRouting
penalty_weight: 0          # no L0 penalty: the held-out sentences decide
route_lr: 0.03             # the gates' own Adam rate: few held-out episodes per batch, part of the epochs
route_fraction: 0.5        # of trainer.max_epochs (rounded up): routes are chosen, then kept
held_out_fraction: 0.25    # of the training set's distinct sentences, each word still heard in the others
seed: null                 # null: torch.initial_seed() (set by seed_everything), as the curriculum
