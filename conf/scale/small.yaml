# @package data
# A quick scale for smoke runs (test: per test set, 10 per interaction); same aspect ratio.
# Select with scale=small (a top-level group that writes into data).
episodes: {train: 480, val: 60, test: 40}
image: {width: 128, height: 72}
# 480 episodes are 1/10 of a study training set: draw 960 per epoch (2 passes) in batches of 8,
# so the study's epoch-counted LR patience (5) spans a few hundred steps, not forty.
batch_size: 8
samples_per_epoch: 960
