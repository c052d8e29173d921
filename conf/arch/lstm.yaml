# @package _global_
# Architecture: the study's network as it is (fusion of the encoders, one LSTM of 256): the
# baseline. Its runs on the comparison's conditions are the grid's (experiments/results/small).
arch:
  name: lstm
