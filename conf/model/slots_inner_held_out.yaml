# SlotModularNetwork whose routes are chosen on held-out sentences of its own training set
# (mmlang.models.InnerHeldOutRouting): in the first half of the epochs the cores learn on the
# other sentences with each slot's route drawn at random; then each slot keeps the route its
# words are most likely under on the held-out ones. No slot's modality is named.
# model=slots_inner_held_out
defaults:
  - slots
  - _self_

_target_: mmlang.models.InnerHeldOutRouting
gates: null                # no hard-concrete gates: the held-out sentences choose each slot's route
penalty_weight: 0          # nothing to charge
route_fraction: 0.5        # of trainer.max_epochs (rounded up): routes are chosen, then kept
held_out_fraction: 0.25    # of the training set's distinct sentences, each word still heard in the others
seed: null                 # null: torch.initial_seed() (set by seed_everything), as the curriculum
validation_margin: null    # null: no validation veto (nats per word frame otherwise)
refit_below: null          # null: no fit check (the training accuracy a slot's words need otherwise)
refit_after: 0.3334        # with refit_below: the share of the epochs after the restart before the check
# With restart (false unless set, as arch=slots_inner_held_out_restart_attention does), it trains
# again from its initial parameters once the routes are chosen; with cover_words (false unless
# set, as arch=slots_inner_covering_attention does), the held-out sentences say as many words of
# each slot as they can.
# With validation_margin (as arch=slots_inner_covering_restart_veto_attention sets), a slot keeps
# only a route that names the validation episodes' words within that many nats per word frame of
# its best route there.
# With refit_below (as arch=slots_inner_covering_restart_refit_attention sets), a slot whose
# training words are named less often than that after refit_after of the restarted training
# reads its next route from a new start.
