# Generate (or resume, or reuse) the datasets of one condition and the shared test sets:
#   python tools/generate.py data=v2_c1_o9_x_a4 scale=study data.generation_workers=2
defaults:
  - _self_
  - data: v1_c6_o4_a4
  - leave_out: study
  - scale: small
  - paths: default
  - hydra: default

experiment_name: generate
