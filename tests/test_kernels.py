"""The CPU kernel pin (mmlang/kernels.py), with real runs: a run computes with the kernels another
CPU generation or vendor would get (AVX2, MKL's COMPATIBLE branch), so the same switches set by
hand change no byte of its features and no bit of its weights; the opt-out gives the CPU's own,
and results.json says which a run used."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from helpers import ROOT
from mmlang.kernels import OPT_OUT, PINNED

#: What a process that asks for nothing gets from ``mmlang.kernels``: ATen's AVX2 kernels.
PINNED_CAPABILITY = "AVX2"


def _train(run_dir: Path, data_dir: Path, **env: str) -> dict:
    base = {k: v for k, v in os.environ.items() if k not in PINNED and k != OPT_OUT}
    done = subprocess.run([sys.executable, str(ROOT / "train.py"), "experiment=tiny", "trainer.max_epochs=2",
                           f"paths.data_dir={data_dir}", f"hydra.run.dir={run_dir}"],
                          env={**base, **env}, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads((run_dir / "results.json").read_text())


def _feature_caches(data_dir: Path) -> dict[str, bytes]:
    return {str(f.relative_to(data_dir)): f.read_bytes() for f in sorted(data_dir.rglob("features/*/episodes/*.memmap"))}


@pytest.mark.long
def test_the_switches_set_by_hand_change_no_feature_byte_and_no_weight_bit(tmp_path: Path) -> None:
    pinned = _train(tmp_path / "pinned", tmp_path / "data")
    by_hand_data = tmp_path / "by_hand_data"
    shutil.copytree(tmp_path / "data", by_hand_data, ignore=shutil.ignore_patterns("features"))  # computed again
    by_hand = _train(tmp_path / "by_hand", by_hand_data, **PINNED)
    kernels = pinned["provenance"]["machine"]["kernels"]
    assert kernels["switches"] == PINNED and kernels["aten_capability"] == PINNED_CAPABILITY
    assert not kernels["torch_loaded_before_pin"] and by_hand["provenance"]["machine"]["kernels"] == kernels
    assert "avx2" in pinned["provenance"]["machine"]["cpu_identity"]["kernel_flags"]
    caches = [_feature_caches(d) for d in (tmp_path / "data", by_hand_data)]
    assert caches[0] and caches[0] == caches[1]
    weights = [torch.load(d / "checkpoints" / "last.ckpt", weights_only=False)["state_dict"]
               for d in (tmp_path / "pinned", tmp_path / "by_hand")]
    assert weights[0].keys() == weights[1].keys() and all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    assert pinned["metrics"] == by_hand["metrics"]


@pytest.mark.long
def test_the_opt_out_keeps_the_cpus_own_kernels_and_says_so(tmp_path: Path) -> None:
    probe = ("import mmlang, json, torch\nfrom mmlang.kernels import record\n"
             "print(json.dumps({**record(), 'best': torch.backends.cpu.get_cpu_capability()}))")
    base = {k: v for k, v in os.environ.items() if k not in PINNED}
    native = json.loads(subprocess.run([sys.executable, "-c", probe], env={**base, OPT_OUT: "1"}, capture_output=True,
                                       text=True, check=True).stdout)
    assert native["setting"] == "native" and native["native_requested"] and not any(native["switches"].values())
    own = subprocess.run([sys.executable, "-c", "import torch; print(torch.backends.cpu.get_cpu_capability())"],
                         env=base, capture_output=True, text=True, check=True).stdout.strip()
    assert native["aten_capability"] == own  # what torch picks on this CPU without mmlang
