# The study's fusion network (mmlang.models.fusion.FusionLSTM).
# Encoders are a dict: their outputs are concatenated in this order and the LSTM's input size
# is computed from them. Examples:
#   model/encoders/vision=conv             (a small CNN trained end to end; default: frozen EfficientNet-Lite0)
#   model/encoders/vision=vgg16            (the study's frozen VGG-16, on cached features)
#   ~model.encoders.joints                 (the no-joints ablation)
#   model.core.hidden_size=128
#   model.core._target_=my_module.GRUCore  (any mmlang.models.RecurrentCore subclass)
defaults:
  - encoders/vision: efficientnet_lite0
  - _self_

_target_: mmlang.models.FusionLSTM
encoders:
  joints:
    _target_: mmlang.models.encoders.JointEncoder
  language:
    _target_: mmlang.models.encoders.LanguageEncoder
core:
  _target_: mmlang.models.LSTMCore
  _partial_: true   # FusionLSTM passes in_features
  hidden_size: 256
  num_layers: 1
  dropout: 0.0      # between LSTM layers (none with one layer)
curriculum:
  _target_: mmlang.models.SlotCurriculum
  active_probs: [0.15, 0.45, 0.40]   # exactly 1, 2, 3 active slots
  seed: null                         # null: torch.initial_seed() (set by seed_everything)
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-3
scheduler:
  _target_: torch.optim.lr_scheduler.ReduceLROnPlateau
  _partial_: true
  mode: max
  factor: 0.1
  patience: 5
monitor: val/free_running/sentence_acc
val_modes: [free_running]
test_modes: [free_running]   # any of free_running, teacher_forced, no_language
test_set_names: null         # null: trainer.datamodule.test_set_names
