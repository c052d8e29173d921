# The follow-up study's encoder-decoder (mmlang.models.encoder_decoder.EncoderDecoderNetwork,
# Volquardsen et al. 2022): an encoder core over the frames' vision and joints, then a decoder
# cell that says the three words. model=encoder_decoder (arch=encoder_decoder in the comparison).
defaults:
  - encoders/vision: efficientnet_lite0   # first: the encoders' order is the core's input layout
  - common@_here_: learner
  - core@encoder_core: lstm               # model/core@model.encoder_core=gru ... swaps it
  - _self_

_target_: mmlang.models.EncoderDecoderNetwork
encoders:
  language: null               # the words are decoded, not read
curriculum:
  active_probs: [0.0, 0.0, 1.0]   # the decoder always says all three words
decoder_size: 256
word_embedding: 32
frames_per_word: [3, 2, 3]     # the teacher's timing at 5 fps (mmlang.language.speech_schedule)
