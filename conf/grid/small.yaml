# @package _global_
# The study's grid at the default experiment's scale: 30 experiments (conf/experiment/grid/)
# x 3 training seeds, one command, resumable:
#   python train.py -m grid=small
#   python train.py -m grid=small 'experiment=grid/v1_c1_o4_a2,grid/nojoints_v1_c1_o4_a2' seed=0
# The grid is the study's network's (arch=lstm), whatever the default experiment's architecture.
defaults:
  - override /arch: lstm

# Every run writes outputs/grid/<scale>/<experiment>/seed_<k>/ and copies its results.json to
# experiments/results/<scale>/<experiment>/seed_<k>/ (committed); a run whose results.json is in
# either place is skipped, one interrupted mid-training resumes from its last.ckpt.
grid:
  scale: small
  # One run's folder, the same under outputs/ and under results_dir.
  run: ${experiment_name}/seed_${seed}
  # Where finished runs' results.json are copied (commit them: a fresh clone resumes too).
  results_dir: ${paths.root_dir}/experiments/results/${grid.scale}
  # true: only generate the datasets and feature caches (cluster phase 1, docs/grid.md, "Running it on a SLURM cluster").
  prepare_only: false

hydra:
  run:
    dir: ${paths.root_dir}/outputs/grid/${grid.scale}/${grid.run}
  sweep:
    dir: ${paths.root_dir}/outputs/grid/${grid.scale}
    subdir: ${grid.run}
  sweeper:
    # Experiment-major: a condition's three seeds run one after another. Overrides on the
    # command line (experiment=..., seed=...) replace these lists. The experiments are the
    # study's naming scheme's (mmlang.data.conditions.GRID_EXPERIMENTS: the 20 conditions with
    # joints, then the 10 V1 ones without), resolved when Hydra's sweeper starts.
    params:
      experiment: ${mmlang.sweep:grid}
      seed: 0,1,2
