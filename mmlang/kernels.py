"""The CPU kernels a run's floating-point numbers come from, pinned to one instruction set.

PyTorch picks its CPU kernels by what the processor offers: ATen's vectorized ops (AVX2 or
AVX-512), oneDNN's convolutions and LSTM (up to AVX-512 and AMX), MKL's matrix products (a
branch per Intel ISA; on other vendors its own choice). Two machines with other instruction sets
then sum in other orders, a frozen feature moves by one fp16 step here and there, and training
amplifies it into another run. mmlang pins all three before torch loads (``mmlang/__init__.py``
calls ``pin`` first), on x86-64: ATen and oneDNN to AVX2 (Intel since 2013, AMD since 2015), and
MKL to its COMPATIBLE branch, the one branch its conditional numerical reproducibility honours on
Intel and non-Intel processors alike. The numbers also depend on the number of intra-op threads
(each thread sums its own share), which is recorded, not pinned: equal digits need equal
``torch.get_num_threads()`` (``OMP_NUM_THREADS``).

``MMLANG_NATIVE_KERNELS=1`` leaves the CPU's own choice (faster on some CPUs, not comparable
across them); a variable the user set is never overridden. ``record()`` says what a run used;
results.json and every feature cache's fingerprint carry it.
"""

from __future__ import annotations

import os
import platform
import sys
from typing import Any

#: The switches and the values mmlang sets: ATen's dispatch, oneDNN's ISA ceiling, MKL's branch.
PINNED: dict[str, str] = {"ATEN_CPU_CAPABILITY": "avx2", "ONEDNN_MAX_CPU_ISA": "AVX2", "MKL_CBWR": "COMPATIBLE"}
#: Set to 1 to keep the CPU's native kernels.
OPT_OUT = "MMLANG_NATIVE_KERNELS"

#: Whether torch was already imported when ``pin`` ran (its kernels may then have been chosen).
_torch_before_pin: bool | None = None


def native_requested() -> bool:
    return os.environ.get(OPT_OUT, "").strip().lower() in {"1", "true", "yes"}


def pin() -> None:
    """Set the switches of ``PINNED`` that the user has not set, on x86-64 and unless
    ``MMLANG_NATIVE_KERNELS`` asks for native kernels. Must run before torch picks a kernel: mmlang's package import does it."""
    global _torch_before_pin
    if _torch_before_pin is None:
        _torch_before_pin = "torch" in sys.modules
    if native_requested() or platform.machine().lower() not in {"x86_64", "amd64"}:
        return
    for name, value in PINNED.items():
        os.environ.setdefault(name, value)


def identity() -> str:
    """The kernel setting in a few words, part of what decides a feature cache's bytes:
    ``native`` or the switches' values (``ATEN_CPU_CAPABILITY=avx2 ...``)."""
    values = {name: os.environ.get(name) for name in PINNED}
    if not any(values.values()):
        return "native"
    return " ".join(f"{name}={value}" for name, value in values.items() if value)


def record() -> dict[str, Any]:
    """What this process computes with: the switches, ATen's capability in use, the intra-op
    threads, and whether torch was loaded before the pin (then the pin may have come too late)."""
    import torch

    return {"setting": identity(), "native_requested": native_requested(),
            "switches": {name: os.environ.get(name) for name in PINNED},
            "aten_capability": torch.backends.cpu.get_cpu_capability(), "threads": torch.get_num_threads(),
            "torch_loaded_before_pin": bool(_torch_before_pin)}
