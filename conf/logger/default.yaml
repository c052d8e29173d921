# wandb offline (sync later with `wandb sync <run dir>/wandb/offline-run-*`), plus the CSV log
# of logger=csv.
defaults:
  - _self_   # wandb first: Lightning's main logger
  - csv

wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  project: mmlang
  name: ${experiment_name}
  save_dir: ${paths.output_dir}
  offline: true
  log_model: false   # log_model=True raises when offline
