# Where datasets are cached (shared by all runs: content-addressed, generated once) and where
# a run writes its logs, checkpoints and results. Relative paths are anchored at the project
# root (root_dir), so a command does the same from any working directory.
root_dir: ${mmlang.root:}
data_dir: ${oc.env:MMLANG_DATA_DIR,${paths.root_dir}/data}
output_dir: ${hydra:runtime.output_dir}
