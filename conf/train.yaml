# The default experiment: V1-C6-O4-A4 at a small scale with frozen EfficientNet-Lite0 features read
# through joint-queried spatial attention (arch=default), end to end on a 2-core machine (data
# generated on first use, training, all four test sets). arch=lstm gives the study's network.
# Pick another with experiment=<name> (conf/experiment/), or override any group or value.
defaults:
  - _self_
  - data: v1_c6_o4_a4
  # leave_out=<name>: which interactions are held out (conf/leave_out/; the study's by default)
  - leave_out: study
  - scale: small
  - model: fusion
  - trainer: default
  - logger: default
  - callbacks: default
  - paths: default
  - hydra: default
  # arch=<name>: an architecture (conf/arch/): default (spatial attention at lr 3e-3), lstm (the
  # study's network), slots_prior, ... Listed before grid and experiment, which may pin it.
  - arch: default
  # grid=small|study: the study's grid, resumable (conf/grid/, experiments/README.md)
  - grid: null
  # comparison=small: architectures on the conditions where the LSTM fails (conf/comparison/)
  - comparison: null
  - experiment: null

# Names the run (output folder, wandb run); experiments set their own.
experiment_name: default
seed: 0
# Resume an interrupted run from a checkpoint (e.g. ${paths.output_dir}/checkpoints/last.ckpt).
ckpt_path: null
# Train; set false to only evaluate ckpt_path.
train: true
