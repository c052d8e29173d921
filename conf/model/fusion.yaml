# The study's fusion network (mmlang.models.fusion.FusionNetwork), the default architecture.
# Encoders are a dict: their outputs are concatenated in this order and the core's input size
# is computed from them. The core is a group (conf/model/core/: lstm, the study's; gru;
# transformer). Examples:
#   model/encoders/vision=conv             (a small CNN trained end to end; default: frozen EfficientNet-Lite0)
#   model/encoders/vision=vgg16            (the study's frozen VGG-16, on cached features)
#   ~model.encoders.joints                 (the no-joints ablation)
#   model/core=transformer                 (another core, with its own arguments)
#   model.core.hidden_size=128
#   model.core._target_=my_module.MyCore   (any mmlang.models.RecurrentCore subclass with the same arguments)
defaults:
  - encoders/vision: efficientnet_lite0   # first: the encoders' order is the core's input layout
  - common@_here_: learner
  - _self_
  - core: lstm   # after _self_, which only places it (core: {} below)

_target_: mmlang.models.FusionNetwork
core: {}   # keeps the core's place in the config; filled by the core group (defaults above)
