# What every architecture in conf/model/ shares (mmlang.models.LanguageLearner's arguments): the
# joint and language encoders (the vision encoder is the group model/encoders/vision), the
# study's slot curriculum, its optimizer and schedule, the monitored metric and the language
# modes evaluated. An architecture's YAML includes it with "- common@_here_: learner".
encoders:
  joints:
    _target_: mmlang.models.encoders.JointEncoder
  language:
    _target_: mmlang.models.encoders.LanguageEncoder
curriculum:
  _target_: mmlang.models.SlotCurriculum
  active_probs: [0.15, 0.45, 0.40]   # exactly 1, 2, 3 active slots
  seed: null                         # null: torch.initial_seed() (set by seed_everything)
modality_dropout: null   # whole-episode dropping of a stream in training (conf/arch/modality_dropout.yaml)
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
