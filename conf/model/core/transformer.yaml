# A causal Transformer encoder over the frames (mmlang.models.TransformerCore), cached keys and
# values for free-running: model/core=transformer
_target_: mmlang.models.TransformerCore
_partial_: true   # FusionNetwork passes in_features
d_model: 256      # also its output size, as the LSTM's 256 units
nhead: 4
num_layers: 2
dim_feedforward: 512
dropout: 0.1      # on the input, attention weights, residual branches and inside the MLP
max_frames: ${data.max_frames}   # the longest episode; a longer sequence is refused
