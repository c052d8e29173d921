# Small CNN trained end to end: CPU-scale runs (e.g. 72x128 frames).
_target_: mmlang.models.encoders.ConvEncoder
out_features: 32
dropout: 0.5
channels: [16, 32, 64, 64]
pool: avg          # avg or max
pool_size: [3, 4]  # rows, columns after pooling
max_shift: 0       # >0: shift each training episode's frames by up to this many pixels
