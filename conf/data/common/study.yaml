# Shared by every study condition: the factory, the leave-out's test interactions and the seed.
_target_: mmlang.data.datamodule.StudyDataModule
# Dataset seed (not the training seed): every run of a condition sees the same episodes.
seed: 0
root: ${paths.data_dir}
test_sets: [test_constant_v1, test_generalization_v1, test_constant_v2, test_generalization_v2]
# The seed drawing the test sets (null: the dataset seed), and further draws of each, evaluated
# beside it as <set>_draw<seed>: how much a result depends on which test episodes were drawn.
test_seed: null
more_test_seeds: []
# Also evaluate train and val with the final model (as train_final, val_final), as the study reports.
report_training_sets: true
batch_size: 32
# Training episodes per epoch (null: one pass); see conf/scale/small.yaml.
samples_per_epoch: null
# Train on the first n episodes of the training split only (null: all of it): a learning curve
# over one split, since the plan of n episodes is the first n of any longer plan.
train_first: null
num_workers: 0
pin_memory: false
# Frames per episode slot; an interaction that would take longer is retried with a new placement.
max_frames: 40
# Keep every split's pixels (false: a split made now passes them from the simulator to the
# frozen features' cache only, one made before drops them once its features are cached; both
# name the restore command, tools/pixels.py action=restore; a model reading pixels keeps them).
# They are nearly all of a split's bytes; the features give the same numbers.
keep_pixels: true
# Check every episode's checksum on load (about a second per thousand episodes at 128x72).
verify: true
# Whose pixels: null for this machine's renderer (missing splits are generated), or a renderer
# kind or identity whose splits are on disk, e.g. data.renderer=lavapipe on a GPU node reading
# data a CPU machine made (no Vulkan device is started to read them).
renderer: null
# Simulator processes for generation (with lavapipe, one renderer thread each: docs/performance.md, "Worker processes").
generation_workers: 2
condition:
  _target_: mmlang.data.conditions.Condition
  # The leave-out (conf/leave_out/, leave_out=<name>; the study's by default): held-out
  # interactions are never in a training or validation set, the constant ones (the same objects
  # and colours with a trained action) are in every training set. Both decide the test sets.
  held_out: ${leave_out.held_out}
  constant: ${leave_out.constant}
