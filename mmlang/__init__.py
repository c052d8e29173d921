"""mmlang: multimodal language learning from simulation, and when it generalizes."""

from mmlang import kernels

kernels.pin()  # before anything loads torch: its CPU kernels are chosen once (mmlang/kernels.py)

from omegaconf import OmegaConf  # noqa: E402

from mmlang.files import PROJECT_ROOT  # noqa: E402

__version__ = "0.1.0"

# ``${mmlang.root:}`` in the configs: the project's root, where relative paths are anchored.
OmegaConf.register_new_resolver("mmlang.root", lambda: str(PROJECT_ROOT), replace=True)


def _sweep(name: str) -> str:
    from mmlang.data.conditions import sweep_experiments

    return sweep_experiments(name)


# ``${mmlang.sweep:grid}`` in the sweep configs: the experiments a sweep runs, from the study's
# naming scheme (mmlang.data.conditions). Hydra's sweeper resolves it when it is instantiated.
OmegaConf.register_new_resolver("mmlang.sweep", _sweep, replace=True)


def _analysis_dir(run: str | None, otherwise: str) -> str:
    from mmlang.analysis.runs import analysis_dir

    return analysis_dir(run, otherwise)


# ``${mmlang.analysis_dir:${analysis.run},<otherwise>}`` in conf/analyze.yaml: a finished run's
# analysis goes to its own folder under experiments/analysis/ (mmlang.analysis.runs).
OmegaConf.register_new_resolver("mmlang.analysis_dir", _analysis_dir, replace=True)


def _leave_out(kind: str, seed: int, *, _root_) -> list:
    from mmlang.data.leave_outs import drawn_for_config

    return drawn_for_config(kind, seed, _root_=_root_)


# ``${mmlang.leave_out:held_out,<seed>}`` in conf/leave_out/drawn.yaml: a leave-out drawn for the
# run's condition (mmlang.data.leave_outs), written out in full in the run's resolved config.
OmegaConf.register_new_resolver("mmlang.leave_out", _leave_out, replace=True)
