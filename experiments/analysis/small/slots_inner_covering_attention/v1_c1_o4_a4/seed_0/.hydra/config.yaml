experiment_name: analyze
seed: 0
ckpt_path: null
train: false
data:
  _target_: mmlang.data.datamodule.StudyDataModule
  seed: 0
  root: ${paths.data_dir}
  test_sets:
  - test_constant_v1
  - test_generalization_v1
  - test_constant_v2
  - test_generalization_v2
  test_seed: null
  more_test_seeds: []
  report_training_sets: true
  batch_size: 8
  samples_per_epoch: 960
  train_first: null
  num_workers: 0
  pin_memory: false
  max_frames: 40
  keep_pixels: true
  verify: true
  renderer: null
  generation_workers: 2
  condition:
    _target_: mmlang.data.conditions.Condition
    held_out: ${leave_out.held_out}
    constant: ${leave_out.constant}
    colours:
      banana:
      - red
      - green
      - blue
      - yellow
      - white
      - brown
      football:
      - red
      - green
      - blue
      - yellow
      - white
      - brown
      bottle:
      - red
      - green
      - blue
      - yellow
      - white
      - brown
      ring:
      - red
      - green
      - blue
      - yellow
      - white
      - brown
    actions:
    - pushed left
    - pushed right
    - picked up
    - put down
    name: v1_c6_o4_a4
    visible_objects: 1
  episodes:
    train: 480
    val: 60
    test: 250
  image:
    width: 128
    height: 72
leave_out:
  name: study
  held_out:
  - - pushed left
    - yellow
    - banana
  - - pushed left
    - white
    - football
  - - pushed right
    - brown
    - bottle
  - - pushed right
    - red
    - ring
  constant:
  - - pushed right
    - yellow
    - banana
  - - pushed right
    - white
    - football
  - - pushed left
    - brown
    - bottle
  - - pushed left
    - red
    - ring
model:
  encoders:
    vision:
      _target_: mmlang.models.encoders.SpatialAttentionEncoder
      out_features: 32
      dropout: 0.5
      cached: true
      features_key: vision_features
      backbone:
        _target_: mmlang.models.encoders.EfficientNetLite0Features
        weights_path: null
        layers:
        - stride16
        pool:
        - grid
        - max
        grid:
        - 3
        - 4
        crop:
        - 0.3
        - 1.0
        - 0.15
        - 0.85
        input_scale: 1.6
        runtime: eager
      d_attention: 64
      heads: 2
      query_from:
      - joints
      use_global: false
    joints:
      _target_: mmlang.models.encoders.JointEncoder
    language:
      _target_: mmlang.models.encoders.LanguageEncoder
  curriculum:
    _target_: mmlang.models.SlotCurriculum
    active_probs:
    - 0.15
    - 0.45
    - 0.4
    seed: null
  modality_dropout: null
  optimizer:
    _target_: torch.optim.Adam
    _partial_: true
    lr: 0.003
  scheduler:
    _target_: torch.optim.lr_scheduler.ReduceLROnPlateau
    _partial_: true
    mode: max
    factor: 0.1
    patience: 5
  monitor: val/free_running/sentence_acc
  val_modes:
  - free_running
  test_modes:
  - free_running
  test_set_names: null
  _target_: mmlang.models.FusionNetwork
  core:
    _target_: mmlang.models.LSTMCore
    _partial_: true
    hidden_size: 256
    num_layers: 1
    dropout: 0.0
trainer:
  _target_: lightning.pytorch.Trainer
  default_root_dir: ${paths.output_dir}
  accelerator: auto
  devices: 1
  max_epochs: 30
  log_every_n_steps: 5
  check_val_every_n_epoch: 1
  gradient_clip_val: 1.0
  deterministic: false
  enable_model_summary: true
logger:
  wandb:
    _target_: lightning.pytorch.loggers.WandbLogger
    project: mmlang
    name: ${experiment_name}
    save_dir: ${paths.output_dir}
    offline: true
    log_model: false
  csv:
    _target_: lightning.pytorch.loggers.CSVLogger
    save_dir: ${paths.output_dir}
    name: csv
callbacks:
  best_checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: ${paths.output_dir}/checkpoints
    filename: best-epoch{epoch:03d}
    monitor: ${model.monitor}
    mode: max
    save_top_k: 1
    save_last: false
    auto_insert_metric_name: false
  last_checkpoint:
    _target_: lightning.pytorch.callbacks.ModelCheckpoint
    dirpath: ${paths.output_dir}/checkpoints
    filename: last
    monitor: null
    save_top_k: 1
    every_n_epochs: 1
    enable_version_counter: false
  learning_rate:
    _target_: lightning.pytorch.callbacks.LearningRateMonitor
    logging_interval: epoch
  study_report:
    _target_: mmlang.callbacks.StudyReport
    output_dir: ${paths.output_dir}
    examples_per_set: 8
paths:
  root_dir: ${mmlang.root:}
  data_dir: /work/main/data
  output_dir: ${hydra:runtime.output_dir}
arch:
  name: spatial_attention
analysis:
  run: experiments/architectures/results/small/slots_inner_covering_attention/v1_c1_o4_a4/seed_0
  retrained_dir: ${paths.root_dir}/outputs/retrained
  data: run
  sets:
  - train
  - val
  - test_constant_v1
  - test_generalization_v1
  - test_constant_v2
  - test_generalization_v2
  steps: 500
  motion_every: 4
  offsets:
    before: 12
    after: 8
  pca_phase: before_action
  attention_episodes: 2
  device: cpu
