# @package _global_
# The routing search (a model *selected* on the dev leave-outs, docs/design.md "Leave-outs"):
# which modality each word slot of slots_attention reads, chosen by generalization on the dev
# leave-outs only. Three candidates (conf/routing/: every slot reads vision, the joints, or
# both, gates fixed), on seed 0 of the dev-tuning conditions on both grid-wide dev leave-outs:
# 12 runs. Each slot keeps the candidate under which its own word generalizes best on average
# over the four (the slots are separate cores, so a slot's route is judged by its own word;
# both on a tie); mmlang.reporting.routing.build_dev_routing_table, which refuses a test
# leave-out's run. conf/arch/slots_selected_attention.yaml holds the selection.
#   python train.py -m comparison=dev_routing
# At slots_prior_attention's learning rate (3e-3, kept on validation by comparison=tuning).
# Runs write outputs/architectures/dev_routing/small/routing_<name>/<leave_out>/<experiment>/seed_0/
# and copy their results.json to experiments/architectures/dev_routing/small/.
defaults:
  - small
  - _self_

grid:
  run: routing_${routing.name}/${leave_out.name}/${experiment_name}/seed_${seed}
  results_dir: ${paths.root_dir}/experiments/architectures/dev_routing/${grid.scale}

hydra:
  run:
    dir: ${paths.root_dir}/outputs/architectures/dev_routing/${grid.scale}/${grid.run}
  sweep:
    dir: ${paths.root_dir}/outputs/architectures/dev_routing/${grid.scale}
  sweeper:
    params:
      arch: slots_attention
      +routing: vision,joints,both
      experiment: ${mmlang.sweep:dev_tuning}
      leave_out: left_banana_ring,left_football_bottle
      seed: 0
      model.optimizer.lr: 3.0e-3
