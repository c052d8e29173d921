"""Where a result came from: the code (git commit, and whether the tree had uncommitted
changes), the library versions, the renderer of its pixels, the machine it ran on and the day.

Stored in every results.json, so a number in a table can be traced to the code and hardware
that made it: ``Commits`` counts the commits, machines and days of a table's runs (listed under
the tables, stamped under their figures). A provenance has ``commit`` (the git hash of the code
that ran; null where it ran outside a git checkout), ``dirty`` (uncommitted changes; null where
unknown), ``machine`` and ``date``; runs recorded before results.json had one count as not
recorded.
"""

from __future__ import annotations

import os
import platform
import subprocess
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

import torch

from mmlang import kernels
from mmlang.files import PROJECT_ROOT

#: The libraries whose versions decide a result (the rest of the stack is pinned through them).
LIBRARIES = ("mmlang", "torch", "lightning", "torchrl", "tensordict", "sapien", "timm")


def git_state(root: Path = PROJECT_ROOT) -> dict[str, Any]:
    """``{"commit", "dirty"}`` of the checkout at ``root``; both None outside a git checkout
    (an installed wheel, a copied tree) or without git."""
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=30, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=30, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": commit, "dirty": bool(status.strip())}


@lru_cache(maxsize=None)
def commit_date(commit: str, root: Path = PROJECT_ROOT) -> str | None:
    """The day (UTC, ``YYYY-MM-DD``) ``commit`` was committed; None where git or the commit is
    not there. Cached: a table asks once per commit, not once per run."""
    try:
        return subprocess.run(["git", "-C", str(root), "show", "-s", "--format=%cd", "--date=format-local:%Y-%m-%d",
                               commit], capture_output=True, text=True, timeout=30, check=True,
                              env={**os.environ, "TZ": "UTC"}).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


@lru_cache(maxsize=None)
def in_history(commit: str, root: Path = PROJECT_ROOT) -> bool | None:
    """Whether ``commit`` is in the history of the checkout at ``root`` (an ancestor of HEAD);
    False for a commit in no branch of it (amended or never pushed), None without git."""
    try:
        done = subprocess.run(["git", "-C", str(root), "merge-base", "--is-ancestor", commit, "HEAD"],
                              capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    if done.returncode in (0, 1) and not done.stderr.strip():
        return done.returncode == 0
    probe = subprocess.run(["git", "-C", str(root), "rev-parse", "--git-dir"], capture_output=True, timeout=30)
    return False if probe.returncode == 0 else None


def library_versions(names: Iterable[str] = LIBRARIES) -> dict[str, str | None]:
    """Installed versions (None for a library that is not installed)."""
    versions: dict[str, str | None] = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


#: CPU flags that decide which floating-point kernels a library may pick (``/proc/cpuinfo`` names).
KERNEL_FLAGS = ("sse4_2", "avx", "avx2", "fma", "f16c", "avx_vnni")
#: Flag families recorded whole: every AVX-512 and AMX extension.
KERNEL_FLAG_PREFIXES = ("avx512", "amx")


def _cpuinfo() -> dict[str, str]:
    """The first processor's entries of ``/proc/cpuinfo`` (empty where there is none)."""
    entries: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if not line.strip():
                break
            key, _, value = line.partition(":")
            entries[key.strip()] = value.strip()
    except OSError:
        pass
    return entries


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what ``platform`` says)."""
    return _cpuinfo().get("model name") or platform.processor() or platform.machine()


def cpu_identity() -> dict[str, Any]:
    """Vendor, family, model and stepping (which generation a model name like ``AMD EPYC`` is),
    and the instruction-set extensions that decide the floating-point kernels."""
    info = _cpuinfo()
    flags = set(info.get("flags", "").split())
    return {"vendor": info.get("vendor_id"), "family": info.get("cpu family"), "model": info.get("model"),
            "stepping": info.get("stepping"),
            "kernel_flags": sorted(f for f in flags if f in KERNEL_FLAGS or f.startswith(KERNEL_FLAG_PREFIXES))}


def machine() -> dict[str, Any]:
    """The hardware a run used: CPU model, generation and kernel-deciding flags, the cores this
    process may use, GPUs, and the CPU kernels it computed with (``mmlang.kernels``)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    gpus = [torch.cuda.get_device_name(i) for i in range(torch.cuda.device_count())] if torch.cuda.is_available() else []
    return {"host": platform.node(), "cpu": cpu_model(), "cpu_identity": cpu_identity(), "cpu_cores": cores,
            "kernels": kernels.record(), "gpus": gpus, "gpu_count": len(gpus),
            "python": platform.python_version(), "platform": platform.platform()}


def machine_label(recorded: dict[str, Any]) -> str:
    """A ``machine()`` record in a few words: ``AMD EPYC (family 26 model 2), 2 cores, no GPU``;
    the family and model (the CPU's generation, which a name like ``AMD EPYC`` leaves open) where
    the record has them."""
    gpus = recorded.get("gpus") or []
    names = sorted(set(gpus))
    gpu = f"{len(gpus)} GPU{'s' if len(gpus) > 1 else ''} ({', '.join(names)})" if gpus else "no GPU"
    identity = recorded.get("cpu_identity") or {}
    generation = (f" (family {identity['family']} model {identity['model']})"
                  if identity.get("family") is not None and identity.get("model") is not None else "")
    return f"{recorded.get('cpu') or 'CPU unknown'}{generation}, {recorded.get('cpu_cores', '?')} cores, {gpu}"


def provenance(renderers: Iterable[str], code: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything above, with the renderers that made the run's pixels (from its datasets'
    specs: naming them never starts a Vulkan device) and the day (UTC) it was recorded;
    ``code``: a ``git_state()`` taken when the run started (default: now)."""
    return {**(code or git_state()), "versions": library_versions(), "renderers": sorted(set(renderers)),
            "machine": machine(), "date": datetime.now(timezone.utc).date().isoformat()}


#: How a table lists runs recorded without a provenance.
NOT_RECORDED = "not recorded"
HEADING = "Commits the runs were made with (results.json provenance; dirty: with uncommitted changes):"


def _runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


@dataclass(frozen=True)
class Commits:
    """Runs per commit (None: a provenance without a commit), how many of them were dirty or
    of unknown state, runs per machine, the days they were recorded, and how many runs have no
    provenance at all."""

    runs: dict[str | None, int] = field(default_factory=dict)
    dirty: dict[str | None, int] = field(default_factory=dict)
    unknown: dict[str | None, int] = field(default_factory=dict)  # dirty: null
    not_recorded: int = 0
    machines: dict[str, int] = field(default_factory=dict)  # machine_label -> runs
    days: tuple[str, ...] = ()  # sorted YYYY-MM-DD

    @classmethod
    def of(cls, runs: Iterable[dict[str, Any]]) -> Commits:
        """Count the commits, machines and days of results.json payloads (or of anything with
        a ``provenance``). A run recorded without its day counts its commit's day: the run came
        on or after it."""
        commits, dirty, unknown, machines, days, missing = Counter(), Counter(), Counter(), Counter(), set(), 0
        for run in runs:
            provenance = run.get("provenance")
            if not isinstance(provenance, dict):
                missing += 1
                continue
            commit = provenance.get("commit")
            commit = None if commit is None else str(commit)
            commits[commit] += 1
            state = provenance.get("dirty")
            if state is None:
                unknown[commit] += 1
            elif state:
                dirty[commit] += 1
            if isinstance(provenance.get("machine"), dict):
                machines[machine_label(provenance["machine"])] += 1
            day = provenance.get("date") or (commit_date(commit) if commit else None)
            if day:
                days.add(day)
        return cls(dict(commits), dict(dirty), dict(unknown), missing, dict(machines), tuple(sorted(days)))

    def lines(self) -> list[str]:
        """One Markdown list item per commit (most runs first), then runs without a commit and
        runs without a provenance: ``- `<hash>`: 12 runs (1 dirty)``, ``- not recorded: 90 runs``;
        a commit that is not in this checkout's history is named as such."""
        known = sorted((c for c in self.runs if c is not None), key=lambda c: (-self.runs[c], c))
        lines = []
        for commit in known:
            notes = [f"{self.dirty[commit]} dirty"] if self.dirty.get(commit) else []
            notes += [f"{self.unknown[commit]} with unknown dirty state"] if self.unknown.get(commit) else []
            notes += ["in no branch of this repository"] if in_history(commit) is False else []
            lines.append(f"- `{commit}`: {_runs(self.runs[commit])}" + (f" ({', '.join(notes)})" if notes else ""))
        if None in self.runs:
            lines.append(f"- commit unknown (not run from a git checkout): {_runs(self.runs[None])}")
        if self.not_recorded:
            lines.append(f"- {NOT_RECORDED}: {_runs(self.not_recorded)}")
        return lines

    def __add__(self, other: Commits) -> Commits:
        """The runs of both."""
        def summed(a: dict, b: dict) -> dict:
            return dict(Counter(a) + Counter(b))
        return Commits(summed(self.runs, other.runs), summed(self.dirty, other.dirty), summed(self.unknown, other.unknown),
                       self.not_recorded + other.not_recorded, summed(self.machines, other.machines),
                       tuple(sorted(set(self.days) | set(other.days))))

    def stamp(self) -> str:
        """One line for under a figure: the commits (short, most runs first), the machines and
        the days; empty without runs."""
        recorded = sum(self.runs.values())
        total = recorded + self.not_recorded
        if not total:
            return ""
        counted = total > 1
        parts = [f"measured {_runs(total)}" if counted else "measured"]
        if recorded:
            commits = sorted(self.runs, key=lambda c: (-self.runs[c], c or ""))
            parts[0] += " at " + ", ".join(self._short(c, counted) for c in commits)
            parts.append("; ".join(m + (f" ({n})" if counted else "")
                                   for m, n in sorted(self.machines.items(), key=lambda kv: -kv[1])) or "machine not recorded")
            parts.append(" to ".join(dict.fromkeys((self.days[0], self.days[-1]))) if self.days else "day not recorded")
        if self.not_recorded:
            parts.append(f"{self.not_recorded} without provenance" if recorded else "provenance not recorded")
        return " · ".join(parts)

    def _short(self, commit: str | None, counted: bool) -> str:
        """``0123456 (12, 1 dirty)`` with counts, ``0123456 (dirty)`` for one run."""
        name, dirty = commit[:7] if commit else "no git checkout", self.dirty.get(commit, 0)
        if counted:
            return f"{name} ({self.runs[commit]}" + (f", {dirty} dirty" if dirty else "") + ")"
        return name + (" (dirty)" if dirty else "")

    def markdown(self) -> str:
        """The heading and the list, for under a table; empty without runs."""
        lines = self.lines()
        return "\n".join([HEADING, "", *lines]) + "\n" if lines else ""
