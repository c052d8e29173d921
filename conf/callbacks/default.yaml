best_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best-epoch{epoch:03d}
  monitor: ${model.monitor}
  mode: max
  save_top_k: 1
  save_last: true
  auto_insert_metric_name: false   # metric names contain "/"
learning_rate:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
study_report:
  _target_: mmlang.callbacks.StudyReport
  output_dir: ${paths.output_dir}
  examples_per_set: 8
