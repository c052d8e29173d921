"""Which Vulkan driver SAPIEN renders with: the order of preference (with fake ICD files where
a real one is absent), the real acceptance check, and the renderer as part of a dataset's
identity."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mmlang.data.conditions import TRAIN, Condition
from mmlang.data.generate import generate
from mmlang.data.storage import DatasetError, SplitSpec, load_split, world_from_config
from mmlang.sim.vulkan import choose_renderer, renderer, find_icds, LAVAPIPE_GLOBS, sapien_accepts


def fake_icd(directory: Path, name: str, library: str, api_version: str = "1.3.0") -> str:
    path = directory / name
    path.write_text(json.dumps({"file_format_version": "1.0.0", "ICD": {"library_path": library, "api_version": api_version}}))
    return str(path)


@pytest.fixture
def icds(tmp_path: Path) -> dict[str, str]:
    return {"lavapipe": fake_icd(tmp_path, "lvp_icd.json", "libvulkan_lvp.so", "1.4.305"),
            "old_lavapipe": fake_icd(tmp_path, "lvp_icd.x86_64.json", "libvulkan_lvp.so", "1.3.230"),
            "swiftshader": fake_icd(tmp_path, "vk_swiftshader_icd.json", "./libvk_swiftshader.so")}


def test_order_user_then_nvidia_then_accepted_lavapipe_then_swiftshader(icds: dict[str, str]) -> None:
    everything = dict(lavapipe_icds=[icds["lavapipe"]], swiftshader_icds=[icds["swiftshader"]])
    user = choose_renderer({"VK_ICD_FILENAMES": icds["swiftshader"]}, lambda: "nvidia 550.1", **everything,
                           accepts=lambda icd: True)
    assert (user.kind, user.icd) == ("swiftshader", icds["swiftshader"])  # the user's choice always wins
    gpu = choose_renderer({}, lambda: "nvidia 550.1", **everything, accepts=lambda icd: True)
    assert (gpu.kind, gpu.icd, gpu.identity) == ("nvidia", None, "nvidia 550.1")  # SAPIEN finds its own ICD
    lavapipe = choose_renderer({}, lambda: None, **everything, accepts=lambda icd: True)
    assert (lavapipe.kind, lavapipe.identity) == ("lavapipe", "lavapipe vulkan 1.4.305")
    refused = choose_renderer({}, lambda: None, lavapipe_icds=[icds["old_lavapipe"]],
                              swiftshader_icds=[icds["swiftshader"]], accepts=lambda icd: icd != icds["old_lavapipe"])
    assert refused.kind == "swiftshader"  # a lavapipe SAPIEN refuses (Mesa 22) is skipped


def test_no_usable_driver_names_the_packages(icds: dict[str, str]) -> None:
    with pytest.raises(RuntimeError, match="bookworm-backports.*mesa-vulkan-drivers.*chromium") as error:
        choose_renderer({}, lambda: None, [icds["old_lavapipe"]], [], accepts=lambda icd: False)
    assert icds["old_lavapipe"] in str(error.value)


def test_acceptance_is_checked_by_sapien_and_cached(tmp_path: Path, icds: dict[str, str]) -> None:
    cache = tmp_path / "probe.json"
    assert not sapien_accepts(icds["swiftshader"], cache)  # its library does not exist: no device
    assert list(json.loads(cache.read_text()).values()) == [False]
    real = [icd for icd in find_icds(LAVAPIPE_GLOBS) if renderer().icd == icd]
    if real:  # the lavapipe this process renders with is accepted by the same check
        assert sapien_accepts(real[0], cache)


@pytest.mark.long
def test_driver_noise_never_reaches_the_terminal() -> None:
    """A fresh process that renders prints nothing on stderr but mmlang's own log lines."""
    code = ("from mmlang.sim.tabletop import Tabletop; from mmlang.sim.world import WorldConfig, CameraConfig;"
            "Tabletop(WorldConfig(camera=CameraConfig(width=32, height=32))).render()")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=os.environ, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "UNSUPPORTED" not in result.stderr and "WARNING" not in result.stderr


def test_a_dataset_of_another_renderer_is_never_reused(tmp_path: Path) -> None:
    condition = Condition(name="renderers", actions=["pushed left"], visible_objects=1, colours={"ring": ["red"]})
    here = SplitSpec(condition, TRAIN, 1, 0, world_from_config(32, 32))
    assert here.renderer == renderer().identity
    generate(here, tmp_path, progress=False)
    other = SplitSpec(condition, TRAIN, 1, 0, world_from_config(32, 32), renderer="swiftshader vulkan 1.3.0")
    assert other.directory(tmp_path) != here.directory(tmp_path)
    with pytest.raises(DatasetError, match="no dataset"):
        load_split(other, tmp_path)
    with pytest.raises(DatasetError, match="renders with"):
        generate(other, tmp_path, progress=False)  # this process cannot make another renderer's pixels
