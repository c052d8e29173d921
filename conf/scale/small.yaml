# @package data
# A quick scale for smoke runs (test: per test set, 10 per interaction); same aspect ratio.
# Select with scale=small (a top-level group that writes into data).
episodes: {train: 240, val: 60, test: 40}
image: {width: 128, height: 72}
