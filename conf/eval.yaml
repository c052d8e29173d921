# Evaluate a checkpoint on any condition's sets:
#   python eval.py ckpt_path=<file.ckpt> [experiment=<the run's experiment>] [data=<condition>]
#       [data.test_sets=[test_generalization_v2]] [data.report_training_sets=false]
# The model config must match the checkpoint's (give the run's experiment and overrides).
defaults:
  - train
  - _self_

experiment_name: eval
train: false
ckpt_path: ???
