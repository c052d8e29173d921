# One SLURM job per run, through hydra-submitit-launcher (pip install hydra-submitit-launcher):
#   python train.py -m grid=study hydra/launcher=slurm hydra.launcher.partition=<your GPU partition>
# A sweep is submitted as one job array; Hydra waits for it to finish. Datasets first, in jobs
# of their own (docs/grid.md, "Running it on a SLURM cluster"): jobs of one condition would otherwise generate the
# same data at once. With trainer=ddp a job gets trainer.devices GPUs and one task per GPU.
defaults:
  - submitit_slurm

# Your cluster's GPU partition (and account, qos where it needs them): hydra.launcher.partition=...
partition: null
account: null
qos: null
# Minutes per job (not measured at the study scale here; raise it with hydra.launcher.timeout_min).
# A timed-out job is requeued up to max_num_timeout times: the run resumes from its last.ckpt,
# dataset generation from its last written episode.
timeout_min: 480
max_num_timeout: 3
# As many GPUs and tasks as the trainer uses (1 without trainer=ddp; tools/generate.py: 1).
nodes: ${oc.select:trainer.num_nodes,1}
gpus_per_node: ${oc.select:trainer.devices,1}
tasks_per_node: ${oc.select:trainer.devices,1}
cpus_per_task: 8
mem_gb: 64
# At most this many jobs of the array run at once.
array_parallelism: 32
# Shell lines before srun, e.g. ["module load cuda", "source .venv/bin/activate"].
setup: []
