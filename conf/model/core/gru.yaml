# GRU layers (mmlang.models.GRUCore), sized as the study's LSTM: model/core=gru
_target_: mmlang.models.GRUCore
_partial_: true   # FusionNetwork passes in_features
hidden_size: 256
num_layers: 1
dropout: 0.0      # between GRU layers (none with one layer)
