# Drop the pixels of a condition's splits (train, val and its test sets) once their frozen
# features are cached, or render them back, byte for byte (tools/pixels.py, mmlang/data/pixels.py):
#   python tools/pixels.py action=drop data=v1_c6_o4_a4 scale=large
#   python tools/pixels.py action=restore data=v1_c6_o4_a4 scale=large
defaults:
  - _self_
  - data: v1_c6_o4_a4
  - leave_out: study
  - scale: small
  - paths: default
  - hydra: default

experiment_name: pixels
action: ???   # drop | restore
