# Lightning DDP: one process per GPU, gradients averaged (trainer=ddp trainer.devices=<GPUs>).
# Under SLURM (hydra/launcher=slurm) srun starts one task per GPU, multiruns included. Without
# it Lightning starts the other processes by rerunning the command line: single runs only, not
# python train.py -m (docs/grid.md, "Running it on a SLURM cluster"). Every process prepares the data and trains on
# its share of every epoch, so:
# - under SLURM, where all tasks start at once, generate datasets and feature caches first
#   (docs/grid.md, "Running it on a SLURM cluster", phase 1); locally the first process has prepared them before it
#   starts the others;
# - data.batch_size is per GPU: the effective batch is devices x num_nodes x data.batch_size;
# - the DataModule shards the data itself (mmlang.data.datamodule): every val and test episode
#   is evaluated exactly once, whatever the device count, and the processes share one shuffled
#   training epoch of data.samples_per_epoch episodes (the remainder of an uneven split is
#   dropped), so Lightning's DistributedSampler is off.
# Runs on CPUs too (gloo): trainer=ddp trainer.accelerator=cpu trainer.devices=2.
defaults:
  - default
  - _self_

accelerator: gpu
strategy: ddp
devices: 4
num_nodes: 1
sync_batchnorm: false   # no batch norm in the models
use_distributed_sampler: false
