# The study's core (mmlang.models.LSTMCore): one LSTM layer of 256 units.
_target_: mmlang.models.LSTMCore
_partial_: true   # FusionNetwork passes in_features
hidden_size: 256
num_layers: 1
dropout: 0.0      # between LSTM layers (none with one layer)
