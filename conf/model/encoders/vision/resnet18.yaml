# Frozen ImageNet ResNet-18 (the follow-up study's encoder) -> Linear(32) -> dropout, on cached
# features. Weights: torchvision's IMAGENET1K_V1 (download, or resnet18-f37072fd.pth copied into
# torch hub's checkpoints dir), or backbone.weights_path=<a resnet18 state_dict .pth>.
_target_: mmlang.models.encoders.FrozenVisionEncoder
out_features: 32
dropout: 0.5
cached: true
features_key: vision_features
backbone:
  _target_: mmlang.models.encoders.ResNet18Features
  weights: IMAGENET1K_V1
  weights_path: null
  layers: [stride16]
  pool: [grid]     # any of avg, max (global), grid (avg over grid cells), concatenated
  grid: [3, 4]
  crop: null          # [top, bottom, left, right] fractions kept before the network; null: whole frame
  input_scale: 1.0
  runtime: eager      # or onnxruntime: several times faster features, not the same bytes on every CPU (mmlang/models/encoders/runtimes.py)
