# @package hydra
run:
  dir: ${paths.root_dir}/outputs/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: ${paths.root_dir}/outputs/${experiment_name}/multirun_${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
