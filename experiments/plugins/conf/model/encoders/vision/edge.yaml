# A researcher's own vision encoder (experiments/plugins/edge_encoder.py), as a config choice:
#   PYTHONPATH=experiments/plugins python train.py \
#       hydra.searchpath=[file://experiments/plugins/conf] model/encoders/vision=edge
_target_: edge_encoder.EdgeEncoder
out_features: 32
dropout: 0.5
