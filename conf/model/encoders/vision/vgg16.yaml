# The study's vision path: frozen ImageNet VGG-16 (25088 features) -> Linear(32) -> dropout.
# cached: features are computed once per data set by model.precompute(data) and read from the
# key vgg16_features; cached=false runs the backbone on pixels every step.
# Weights: torchvision's IMAGENET1K_V1 (downloaded into torch hub's checkpoints dir, or copied
# there as vgg16-397923af.pth), or weights_path=<a vgg16 state_dict .pth>.
_target_: mmlang.models.encoders.VGG16Encoder
out_features: 32
dropout: 0.5
weights: IMAGENET1K_V1
weights_path: null
cached: true
features_key: vgg16_features
cache_dtype: float16
batch_size: 64
