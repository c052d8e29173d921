# @package data
# The study's scale: episodes per split (test: per test set, 500 per interaction) and camera.
episodes: {train: 5000, val: 2500, test: 2000}
image: {width: 398, height: 224}
