# Linear probes, factorization scores and pictures of a trained network's free-running state
# (tools/analyze.py, mmlang/analysis/, docs/analysis.md):
#   python tools/analyze.py ckpt_path=outputs/default/<run>/checkpoints/last.ckpt
#   python tools/analyze.py ckpt_path=<ckpt> "analysis.sets=[train,val,test_generalization_v1]"
#   python tools/analyze.py ckpt_path=<ckpt> analysis.data=config data=v2_c6_o4_a4 scale=tiny
#   python tools/analyze.py analysis.run=experiments/results/small/v1_c1_o4_a4/seed_0
#   python tools/analyze.py -m analysis.run=<run>,<run>,...
# analysis.run: a finished run's folder (its results.json); its checkpoint, or the run retrained
# into analysis.retrained_dir when the checkpoint is gone. Its analysis goes to
# experiments/analysis/<grid>/<architecture>/<experiment>/[<variant>/]seed_<k>/ (committed; mmlang.analysis.runs.run_name).
# The model is the one the checkpoint records (any architecture); the data, by default, the one
# its run recorded (its results.json or .hydra/config.yaml).
defaults:
  - train
  - _self_

experiment_name: analyze
train: false
ckpt_path: null           # a checkpoint to analyse, or
analysis:
  run: null               # a finished run (exactly one of the two)
  retrained_dir: ${paths.root_dir}/outputs/retrained   # where a run whose checkpoint is gone is retrained
  data: run               # run: the data config of the checkpoint's run; config: this config's data (its overrides apply)
  # train fits the probes (their weight decay chosen on held-out train episodes); val and every
  # other set listed are scored; train and val are required
  sets: [train, val, test_constant_v1, test_generalization_v1, test_constant_v2, test_generalization_v2]
  steps: 500              # full-batch Adam steps of each probe fit
  motion_every: 4         # every 4th motion frame of each train episode fits the motion probe
  offsets: {before: 12, after: 8}   # the per-frame probes: frames -12 .. 7 from the first word
  pca_phase: before_action          # the phase whose states the PCA figure shows (mmlang.analysis.states.PHASES)
  attention_episodes: 2   # episodes per scored set on the attention sheet (models with attention over the image)
  device: cpu

hydra:
  run:
    dir: ${mmlang.analysis_dir:${analysis.run},${paths.root_dir}/outputs/analyze/${now:%Y-%m-%d_%H-%M-%S}}
  sweep:
    dir: ${paths.root_dir}/outputs/analyze/multirun_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${mmlang.analysis_dir:${analysis.run},${hydra.job.num}}
