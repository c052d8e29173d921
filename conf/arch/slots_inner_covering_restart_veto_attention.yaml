# @package _global_
# Architecture: slots_inner_covering_restart_attention (the covering draw, 15 route epochs, the
# restart) with the validation veto (mmlang.models.InnerHeldOutRouting's validation_margin): a
# slot keeps the route its held-out training sentences are most likely under, among the routes
# that name the validation episodes' words (trained combinations) at least half as likely per
# word frame as the slot's best route there (log 2 nats, a bound stated before any run, not
# tuned). No slot's modality named, no leave-out read. At the learned model's rate.
defaults:
  - slots_inner_covering_restart_attention

model:
  validation_margin: 0.6931   # log 2

arch:
  name: slots_inner_covering_restart_veto_attention
