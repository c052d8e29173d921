# wandb offline (sync later with `wandb sync <run dir>/wandb/offline-run-*`) and a CSV log.
wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  project: mmlang
  name: ${experiment_name}
  save_dir: ${paths.output_dir}
  offline: true
  log_model: false   # log_model=True raises when offline
csv:
  _target_: lightning.pytorch.loggers.CSVLogger
  save_dir: ${paths.output_dir}
  name: csv
