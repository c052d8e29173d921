"""Where a result came from: the code (git commit, and whether the tree had uncommitted
changes), the library versions, the renderer of its pixels, the machine it ran on and the day.

Stored in every results.json, so a number in a table can be traced to the code and hardware
that made it (``tools/make_table.py`` lists the commits of a table's runs).
"""

from __future__ import annotations

import os
import platform
import subprocess
from collections.abc import Iterable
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
    """A ``machine()`` record in a few words: ``AMD EPYC, 2 cores, no GPU``."""
    gpus = recorded.get("gpus") or []
    names = sorted(set(gpus))
    gpu = f"{len(gpus)} GPU{'s' if len(gpus) > 1 else ''} ({', '.join(names)})" if gpus else "no GPU"
    return f"{recorded.get('cpu') or 'CPU unknown'}, {recorded.get('cpu_cores', '?')} cores, {gpu}"


def provenance(renderers: Iterable[str], code: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything above, with the renderers that made the run's pixels (from its datasets'
    specs: naming them never starts a Vulkan device) and the day (UTC) it was recorded;
    ``code``: a ``git_state()`` taken when the run started (default: now)."""
    return {**(code or git_state()), "versions": library_versions(), "renderers": sorted(set(renderers)),
            "machine": machine(), "date": datetime.now(timezone.utc).date().isoformat()}
