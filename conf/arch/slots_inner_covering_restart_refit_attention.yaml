# @package _global_
# Architecture: slots_inner_covering_restart_attention (the covering draw, 15 route epochs, the
# restart) with the fit check (mmlang.models.InnerHeldOutRouting's refit_below): after 15 of
# the 30 epochs through the kept routes, a slot that names fewer than eight in ten of its words
# in that epoch's training episodes (free-running) gives up its route for the next best by the
# held-out sentences, and the network trains the last 15 epochs from its initial parameters.
# Reads only its training set. The two bounds were set from the validation curves of
# slots_inner_covering_restart_veto_attention's V1-C1-O9-notX-A4 seeds (by then the object slots
# that fit were close to their end; the one that did not had stopped rising), never from a test
# set. No slot's modality named. At the learned model's rate.
defaults:
  - slots_inner_covering_restart_attention

model:
  refit_below: 0.8
  refit_after: 0.5

arch:
  name: slots_inner_covering_restart_refit_attention
