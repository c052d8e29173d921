# @package data
# Smoke-test scale: a handful of 64x36 episodes per split (for tests and quick checks).
episodes: {train: 16, val: 8, test: 4}
image: {width: 64, height: 36}
