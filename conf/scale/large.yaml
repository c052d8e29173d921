# @package data
# The study's episode counts (5000 train, 2500 val) at the small scale's 128x72 frames and frozen
# read-out, with 1000 episodes per test set (binomial standard error about 1.3 points, against
# 2.7 for the small scale's 250). Select with scale=large; the grid at this scale is grid=large.
episodes: {train: 5000, val: 2500, test: 1000}
image: {width: 128, height: 72}
# Every epoch draws 5000 training episodes in batches of 32 (156 steps): one pass of the whole
# split, several of a learning curve's smaller ones (data.train_first), so every training-set
# size gets the same steps and the study's epoch-counted LR patience (5).
batch_size: 32
samples_per_epoch: 5000
