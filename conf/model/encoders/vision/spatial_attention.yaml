# Attention over the frozen EfficientNet-Lite0 grid cells, queried by the arm's joints: a read-out
# that can bind the sentence to the acted-on object when a distractor is on the table (V2).
# Everything of efficientnet_lite0.yaml is kept (its backbone, so the same feature cache is read,
# and out_features, dropout, cached, features_key); only the read-out head differs:
# mmlang.models.encoders.SpatialAttentionEncoder. Its cells are the backbone's grid pool (3x4);
# the last attention weights are the encoder's last_attention, [B, T, heads, cells].
defaults:
  - efficientnet_lite0
  - _self_

_target_: mmlang.models.encoders.SpatialAttentionEncoder
d_attention: 64          # width of the cell tokens, the query and each read (a multiple of heads)
heads: 2                 # each attends over the cells with d_attention / heads dimensions
query_from: [joints]     # any of joints, language (the previous word and mask neurons: stepped frame by frame)
use_global: false        # true: also read the backbone's avg/max segments, which mix every object
