best_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: best-epoch{epoch:03d}
  monitor: ${model.monitor}
  mode: max
  save_top_k: 1
  save_last: false                 # last.ckpt is last_checkpoint's
  auto_insert_metric_name: false   # metric names contain "/"
# The state after the last finished epoch, always (whatever the monitored metric did): a rerun
# of the same command in the same run dir, or of a grid run, continues from it.
last_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: last
  monitor: null
  save_top_k: 1                    # one file, overwritten each epoch (written atomically)
  every_n_epochs: 1
  enable_version_counter: false    # never last-v1.ckpt beside a stale last.ckpt
learning_rate:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
study_report:
  _target_: mmlang.callbacks.StudyReport
  output_dir: ${paths.output_dir}
  examples_per_set: 8
