# @package _global_
# Architecture: the study's fusion network trained with whole-episode modality dropout
# (mmlang.models.ModalityDropout): each training episode loses its vision stream with
# probability 0.25 or its joint stream with 0.25 (never both), so that the joints' route to the
# action, the one that transfers to unseen combinations, is not starved by vision's. Learned end
# to end: which stream a word comes from is not told; evaluation sees both streams.
model:
  modality_dropout:
    _target_: mmlang.models.ModalityDropout
    probs: {vision: 0.25, joints: 0.25}
    seed: null   # null: torch.initial_seed() (set by seed_everything), as the curriculum

arch:
  name: modality_dropout
