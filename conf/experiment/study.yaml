# @package _global_
# The study's network (arch=lstm) at the study's scale: 398x224 frames, frozen ImageNet VGG-16
# (features cached once per split), 5000/2500 train/val and 2000 per test set. Any condition:
# data=<condition>, e.g.
#   python train.py experiment=study data=v2_c6_o9_notx_a4 seed=1
# Needs a GPU for days-not-weeks, about 80 GB of disk per condition (docs/performance.md), and the VGG-16 weights
# (model.encoders.vision.backbone.weights_path=... where they cannot be downloaded).
defaults:
  - override /arch: lstm
  - override /scale: study
  - override /model/encoders/vision: vgg16

experiment_name: study_${data.condition.name}
data:
  batch_size: 64
  num_workers: 4
  generation_workers: 2
trainer:
  max_epochs: 100
