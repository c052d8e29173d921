# @package _global_
# Architecture: the follow-up study's encoder-decoder (encode the frames, then decode the three words).
defaults:
  - override /model: encoder_decoder

arch:
  name: encoder_decoder
