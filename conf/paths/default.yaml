# Where datasets are cached (shared by all runs: content-addressed, generated once) and where
# a run writes its logs, checkpoints and results.
data_dir: ${oc.env:MMLANG_DATA_DIR,data}
output_dir: ${hydra:runtime.output_dir}
