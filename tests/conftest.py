"""Shared fixtures: one small-image tabletop env and controller per test session (the first
picture in a process compiles SwiftShader's shaders, about 12 s, so envs are reused)."""

from __future__ import annotations

import pytest
import torch

from mmlang.envs import ScriptedController, TabletopEnv
from mmlang.sim.tabletop import CameraConfig, WorldConfig

SMALL_WORLD = WorldConfig(camera=CameraConfig(width=96, height=54))


@pytest.fixture(scope="session")
def env() -> TabletopEnv:
    return TabletopEnv(SMALL_WORLD)


@pytest.fixture(scope="session")
def controller() -> ScriptedController:
    return ScriptedController(SMALL_WORLD)


@pytest.fixture(autouse=True)
def seeded() -> None:
    """Every test starts from the same torch random state, whatever ran before it."""
    torch.manual_seed(0)
