# Drop the pixels of a run's splits (train, val and its test sets) once their frozen features
# are cached, or render them back, byte for byte (tools/pixels.py, mmlang/data/pixels.py). It
# composes the training config, so a train.py command's overrides name the same splits:
#   python tools/pixels.py action=drop data=v1_c6_o4_a4 scale=large
#   python tools/pixels.py action=restore grid=leave_outs experiment=grid/v1_c1_o4_a4 leave_out=left_bottle_ring
defaults:
  - train
  - _self_

experiment_name: pixels
action: ???   # drop | restore

# Its own log folder, never a run's (a grid's config points hydra.run.dir at its run folder).
hydra:
  run:
    dir: ${paths.root_dir}/outputs/pixels/${now:%Y-%m-%d_%H-%M-%S}
