"""Shared fixtures: one small-image tabletop env and controller per test session (the first
picture in a process compiles the renderer's shaders, seconds on a CPU driver, so envs are
reused), one dataset cache per session, and the same torch random state for every test."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from mmlang.envs import ScriptedController, TabletopEnv
from mmlang.sim.world import CameraConfig, WorldConfig

SMALL_WORLD = WorldConfig(camera=CameraConfig(width=96, height=54))


@pytest.fixture(scope="session")
def env() -> TabletopEnv:
    return TabletopEnv(SMALL_WORLD)


@pytest.fixture(scope="session")
def controller() -> ScriptedController:
    return ScriptedController(SMALL_WORLD)


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One dataset cache for the whole session: every test asking for the same data reuses it."""
    return tmp_path_factory.mktemp("data")


@pytest.fixture(autouse=True)
def seeded() -> None:
    """Every test starts from the same torch random state, whatever ran before it."""
    torch.manual_seed(0)
