"""The ``${mmlang.*:}`` resolvers the configs use, registered once when mmlang is imported.

Each resolver imports what it needs when it is called, so registering them loads nothing heavy.
"""

from omegaconf import OmegaConf

from mmlang.files import PROJECT_ROOT


def _sweep(name: str) -> str:
    from mmlang.data.conditions import sweep_experiments

    return sweep_experiments(name)


def _architectures(which: str) -> str:
    from mmlang.architectures import sweep_architectures

    return sweep_architectures(which)


def _analysis_dir(run: str | None, otherwise: str) -> str:
    from mmlang.analysis.runs import analysis_dir

    return analysis_dir(run, otherwise)


def _leave_out(kind: str, seed: int, *, _root_) -> list:
    from mmlang.data.leave_outs import drawn_for_config

    return drawn_for_config(kind, seed, _root_=_root_)


def register() -> None:
    """Register every resolver (again, if already registered: tests reload configs freely)."""
    # ``${mmlang.root:}``: the project's root, where relative paths are anchored.
    OmegaConf.register_new_resolver("mmlang.root", lambda: str(PROJECT_ROOT), replace=True)
    # ``${mmlang.sweep:grid}`` in the sweep configs: the experiments a sweep runs, from the
    # study's naming scheme (mmlang.data.conditions); Hydra's sweeper resolves it.
    OmegaConf.register_new_resolver("mmlang.sweep", _sweep, replace=True)
    # ``${mmlang.architectures:compared}`` in conf/comparison/: the architectures of conf/arch/
    # a sweep runs (mmlang.architectures), so a new architecture's YAML joins the comparison.
    OmegaConf.register_new_resolver("mmlang.architectures", _architectures, replace=True)
    # ``${mmlang.analysis_dir:${analysis.run},<otherwise>}`` in conf/analyze.yaml: a finished
    # run's analysis goes to its own folder under experiments/analysis/ (mmlang.analysis.runs).
    OmegaConf.register_new_resolver("mmlang.analysis_dir", _analysis_dir, replace=True)
    # ``${mmlang.leave_out:held_out,<seed>}`` in conf/leave_out/drawn.yaml: a leave-out drawn for
    # the run's condition (mmlang.data.leave_outs), written out in full in the resolved config.
    OmegaConf.register_new_resolver("mmlang.leave_out", _leave_out, replace=True)
