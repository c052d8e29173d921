# Every committed table folder and the command that writes it from committed results (run from
# the project root). `tools/rebuild_tables.py` runs them all (--check: into a scratch folder,
# reporting every text file that differs from the committed one); tests/test_committed_tables.py
# fails on any difference, so no committed table drifts from the results.json it is made from.
- out: experiments/tables/small
  command: tools/make_table.py experiments/results/small
- out: experiments/tables/small_six_seeds
  command: >-
    tools/make_table.py experiments/results/small_more_seeds
    experiments/results/small/v1_c1_o9_notx_a4 experiments/results/small/v1_c1_o9_x_a4
    experiments/results/small/nojoints_v1_c1_o9_notx_a4 experiments/results/small/nojoints_v1_c1_o9_x_a4
    experiments/results/small/v1_c6_o4_a4 experiments/results/small/v1_c6_o9_notx_a4
- out: experiments/tables/small_fullframe
  command: tools/make_table.py experiments/results/small_fullframe
- out: experiments/tables/small_data_seeds
  command: tools/make_table.py experiments/results/small_data_seeds --variance
- out: experiments/tables/small_leave_outs
  command: >-
    tools/make_table.py experiments/results/small --leave-outs experiments/results/small_leave_outs
    --draws experiments/results/small_data_seeds
- out: experiments/tables/large
  command: tools/make_table.py experiments/results/large --beside experiments/results/small
- out: experiments/tables/large
  command: tools/make_table.py experiments/results/large_learning_curve experiments/results/large --learning-curve
- out: experiments/tables/large_pooled
  command: tools/make_table.py experiments/results/large_pooled
- out: experiments/architectures/tables/small
  command: >-
    tools/make_table.py experiments/results/small
    --architectures experiments/architectures/results/small
    experiments/architectures/tuning/small/encoder_decoder/lr_0.0003
    experiments/architectures/tuning/small/slots_mdl/lr_0.0003
    experiments/architectures/tuning/small/slots_prior/lr_0.0003
    experiments/architectures/tuning/small/spatial_attention/lr_0.003
    experiments/architectures/tuning/small/slots_prior_attention/lr_0.003
    --tuning experiments/architectures/tuning/small
- out: experiments/analysis/summary
  command: tools/summarize_analyses.py experiments/analysis/small
- out: experiments/analysis/summary_large
  command: tools/summarize_analyses.py experiments/analysis/large experiments/analysis/large_pooled
- out: experiments/architectures/tables/dev_tuning
  command: tools/make_table.py experiments/architectures/dev_tuning/small --dev-tuning
- out: experiments/architectures/tables/dev_routing
  command: tools/make_table.py experiments/architectures/dev_routing/small --dev-routing
- out: experiments/architectures/tables/small_leave_outs
  command: >-
    tools/make_table.py experiments/results/small experiments/results/small_leave_outs
    experiments/architectures/results/small
    experiments/architectures/tuning/small/encoder_decoder/lr_0.0003
    experiments/architectures/tuning/small/slots_mdl/lr_0.0003
    experiments/architectures/tuning/small/slots_prior/lr_0.0003
    experiments/architectures/tuning/small/spatial_attention/lr_0.003
    experiments/architectures/tuning/small/slots_prior_attention/lr_0.003
    experiments/architectures/leave_outs/small --across-leave-outs
- out: experiments/architectures/tables/large
  command: >-
    tools/make_table.py experiments/results/large
    --architectures experiments/architectures/results/large
