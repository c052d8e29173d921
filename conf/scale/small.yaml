# @package data
# The default scale, sized for a 2-core machine (test: per test set, about 62 per interaction,
# enough to tell conditions apart: binomial noise about +-3 points); same aspect ratio.
# Select with scale=small (a top-level group that writes into data).
episodes: {train: 480, val: 60, test: 250}
image: {width: 128, height: 72}
# 480 episodes are 1/10 of a study training set: draw 960 per epoch (2 passes) in batches of 8,
# so the study's epoch-counted LR patience (5) spans a few hundred steps, not forty.
batch_size: 8
samples_per_epoch: 960
