# The study's vision path: frozen ImageNet VGG-16, conv5 pooled to 7x7 (25088 features)
# -> Linear(32) -> dropout. Features are computed once per data set and cached beside it
# (mmlang.data.features); training reads them from the key vision_features.
# Weights: torchvision's IMAGENET1K_V1 (downloaded into torch hub's checkpoints dir, or copied
# there as vgg16-397923af.pth), or backbone.weights_path=<a vgg16 state_dict .pth>.
_target_: mmlang.models.encoders.FrozenVisionEncoder
out_features: 32
dropout: 0.5
cached: true
features_key: vision_features
backbone:
  _target_: mmlang.models.encoders.VGG16Features
  weights: IMAGENET1K_V1
  weights_path: null
  layers: [final]
  pool: [grid]     # any of avg, max (global), grid (avg over grid cells), concatenated
  grid: [7, 7]
  crop: null          # [top, bottom, left, right] fractions kept before the network; null: whole frame
  input_scale: 1.0
  runtime: eager      # or onnxruntime: several times faster features, not the same bytes on every CPU (mmlang/models/encoders/runtimes.py)
