"""The architectures: one YAML each in ``conf/arch/`` (its name and the model it builds). The
comparison and its tuning sweep what this module lists (``${mmlang.architectures:...}``), so an
architecture added as a YAML joins them with no other file changed (docs/extending.md)."""

from __future__ import annotations

from mmlang.files import PROJECT_ROOT

ARCH_DIR = PROJECT_ROOT / "conf" / "arch"
#: The study's network: the baseline every architecture is tested against.
BASELINE = "lstm"
#: ``conf/arch/default.yaml``: the default experiment's pick among the others (an architecture
#: at a kept learning rate), not an architecture of its own.
DEFAULT = "default"
#: What ``${mmlang.architectures:<which>}`` lists: ``all`` (the tuning: every architecture, the
#: baseline too) or ``compared`` (the comparison: all but the baseline, whose runs are the grid's).
SELECTIONS = ("all", "compared")


def architectures(which: str = "all") -> tuple[str, ...]:
    """The architectures of ``conf/arch/`` (alphabetical), for a selection of ``SELECTIONS``."""
    if which not in SELECTIONS:
        raise ValueError(f"unknown selection of architectures {which!r}; selections: {', '.join(SELECTIONS)}")
    names = sorted(p.stem for p in ARCH_DIR.glob("*.yaml") if p.stem != DEFAULT)
    return tuple(n for n in names if which == "all" or n != BASELINE)


def sweep_architectures(which: str) -> str:
    """A selection as Hydra's sweeper reads it: ``gru,lstm,...``."""
    return ",".join(architectures(which))
