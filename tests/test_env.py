"""The tabletop environment with real SAPIEN physics and rendering at small sizes."""

from __future__ import annotations

import dataclasses
import doctest
import functools
import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Categorical
from torchrl.envs import ParallelEnv
from torchrl.envs.utils import check_env_specs

from mmlang.actions import Action, action_for
from mmlang.actions.push import PushLeft
from mmlang.envs import ScriptedController, TabletopEnv
from mmlang.envs import tabletop_env
from mmlang.envs.recording import InteractionFailed, record
from mmlang.language import NA, OBJECT_WORDS, VOCABULARY, sentence_ids, speech_schedule
from mmlang.models.encoders import JointEncoder
from mmlang.sim.arm import JOINT_LIMITS_DEG
from mmlang.sim.objects import COLOURS, object_geometry
from mmlang.sim.tabletop import _place_in_order, sample_placements
from mmlang.sim.world import WorldConfig

from conftest import SMALL_WORLD

ACTIONS = ("pushed left", "pushed right", "picked up", "put down")


def test_specs_pass_torchrls_check(env: TabletopEnv) -> None:
    check_env_specs(env, seed=0)
    spec = env.observation_spec
    assert isinstance(spec["word"], Categorical) and spec["word"].space.n == len(VOCABULARY)
    assert isinstance(spec["interaction"], Categorical) and isinstance(spec["distractor"], Categorical)
    # readings in degrees within the arm's limits (the encoder scales by the same limits), commands in radians
    assert spec["joints"].space.low.tolist() == [lo for lo, _ in JOINT_LIMITS_DEG]
    assert spec["joints"].space.high.tolist() == [hi for _, hi in JOINT_LIMITS_DEG]
    assert torch.allclose(env.action_spec["action"].space.high[:6].double(),
                          torch.tensor(JOINT_LIMITS_DEG, dtype=torch.float64)[:, 1].deg2rad())
    encoder = JointEncoder()
    assert torch.equal(encoder(spec["joints"].space.high.view(1, 1, 6)), torch.ones(1, 1, 6))


def test_the_class_docstring_example_runs() -> None:
    """The Specs/Examples block of TabletopEnv is true: its example runs as written."""
    assert doctest.testmod(tabletop_env, raise_on_error=True).attempted >= 3


def test_rollout_is_one_described_interaction(env: TabletopEnv, controller: ScriptedController) -> None:
    start = TensorDict({"interaction": torch.tensor(sentence_ids("picked up", "blue", "cup")),
                        "episode_seed": torch.tensor(1)}, batch_size=[])
    rollout = env.rollout(64, controller, tensordict=env.reset(start), auto_reset=False, break_when_any_done=True)
    n = rollout.shape[0]
    cam = SMALL_WORLD.camera
    assert rollout["pixels"].shape == (n, cam.height, cam.width, 3) and rollout["pixels"].dtype == torch.uint8
    assert rollout["next", "pixels"].shape == (n, cam.height, cam.width, 3)
    assert rollout["next", "joints"].shape == (n, 6) and rollout["action"].shape == (n, 7)
    assert rollout["next", "done"][-1].item() and not rollout["next", "done"][:-1].any()
    assert rollout["next", "success"][-1].item()
    words = rollout["next", "word"].tolist()
    speech = speech_schedule(SMALL_WORLD.fps, sentence_ids("picked up", "blue", "cup"))
    assert words[-len(speech):] == speech  # the teacher speaks after the motion...
    assert set(words[:-len(speech)]) == {NA}  # ...and says nothing before
    assert (rollout["joints"].abs() <= 360).all()  # degrees, not radians
    assert rollout["joints"].abs().max() > 10


def test_same_seed_same_trajectory_and_image_bytes(env: TabletopEnv, controller: ScriptedController) -> None:
    interaction = ("pushed right", "green", "star")
    first = record(env, controller, interaction, ("red", "apple"), episode_seed=11).frames
    record(env, controller, ("put down", "blue", "book"), None, episode_seed=3)  # history must not matter
    again = record(env, controller, interaction, ("red", "apple"), episode_seed=11).frames
    assert torch.equal(first["joints"], again["joints"])
    assert torch.equal(first["pixels"], again["pixels"])
    other = record(env, controller, interaction, ("red", "apple"), episode_seed=12).frames
    assert not torch.equal(first["object_pose"][0], other["object_pose"][0])


@pytest.mark.parametrize("action", ACTIONS)
def test_each_action_has_its_physical_outcome(env: TabletopEnv, controller: ScriptedController, action: str) -> None:
    """Several placements and objects: success is judged by physics, then checked here too."""
    for seed, obj in enumerate(("banana", "cup", "football")):
        rec = record(env, controller, (action, "red", obj), None, episode_seed=100 + seed)
        start, end = rec.frames["object_pose"][0, 0].numpy(), rec.frames["object_pose"][-1, 0].numpy()
        shift = end[:2] - start[:2]
        if action.startswith("pushed"):
            sign = 1 if action == "pushed left" else -1
            assert sign * shift @ SMALL_WORLD.left_direction[:2] > 0.03
            assert abs(end[2]) < 0.03  # still on the table
        elif action == "picked up":
            assert end[2] - start[2] > 0.05
        else:
            assert start[2] > 0.05 and abs(end[2]) < 0.01
            assert rec.frames["gripper"][-1, 0] > rec.frames["gripper"][0, 0]  # released


def test_left_and_right_are_as_seen_by_the_camera(env: TabletopEnv, controller: ScriptedController) -> None:
    """A pushed-left object moves to the left of the picture."""
    def centroid_x(frame: np.ndarray) -> float:
        red = (frame[..., 0] > 150) & (frame[..., 1] < 80) & (frame[..., 2] < 80)
        return float(np.nonzero(red)[1].mean())

    for action, sign in (("pushed left", -1), ("pushed right", 1)):
        pixels = record(env, controller, (action, "red", "book"), None, episode_seed=5).frames["pixels"].numpy()
        assert sign * (centroid_x(pixels[-1]) - centroid_x(pixels[0])) > 3


def test_overlapped_rendering_records_the_same_bytes(env: TabletopEnv, controller: ScriptedController) -> None:
    """Drawing a frame while the next is simulated changes when pictures arrive, not what they
    are: every recorded array equals in-step rendering's, and the env still passes its specs."""
    overlapped = TabletopEnv(SMALL_WORLD, overlap_rendering=True)
    check_env_specs(overlapped, seed=0)
    keys = overlapped.observation_spec.keys()
    assert "previous_pixels" in keys and "pixels" not in keys
    for interaction, distractor, seed in ((("put down", "blue", "book"), ("red", "apple"), 3),
                                          (("pushed left", "white", "football"), None, 8)):
        expected = record(env, controller, interaction, distractor, seed)
        got = record(overlapped, controller, interaction, distractor, seed)
        assert got.attempts == expected.attempts
        for key in expected.frames.keys():
            assert torch.equal(got.frames[key], expected.frames[key]), key
    interaction = TensorDict({"interaction": torch.tensor(sentence_ids("pushed right", "red", "cup"))}, [])
    first = env.reset(interaction.clone())["pixels"]
    start = overlapped.reset(interaction.clone())
    assert not start["previous_pixels"].any()  # no frame before the first
    assert torch.equal(overlapped.step(controller(start))["next", "previous_pixels"], first)
    with pytest.raises(RuntimeError, match="overlap_rendering=True"):
        env.final_pixels()


@pytest.mark.long
def test_a_world_dropped_while_its_picture_is_drawn_waits_for_it() -> None:
    """An overlapped env left mid-episode frees its world with a picture in flight: that
    crashed the renderer (segfault) until the world waited for it. In a fresh process, so a
    crash fails this test instead of the run."""
    code = ("from mmlang.sim.tabletop import Placement, Tabletop; from mmlang.sim.world import CameraConfig, WorldConfig\n"
            "world = WorldConfig(camera=CameraConfig(width=398, height=224))\n"
            "for _ in range(30):\n"
            "    t = Tabletop(world); t.set_objects([Placement('banana', 'yellow', 0.26, 0.0, 0.3)]); t.submit_picture(); del t\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=os.environ, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]


class _NoPush(PushLeft):
    """A push that stops before the object: always fails its outcome check. (It inherits its
    word, so defining it registers nothing; the test swaps it in explicitly.)"""

    push_distance = -0.05


def test_failed_attempts_are_retried_and_never_recorded(env: TabletopEnv, controller: ScriptedController,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(Action.registry, "pushed left", _NoPush)
    with pytest.raises(InteractionFailed, match="failed 3 attempts"):
        record(env, controller, ("pushed left", "red", "cup"), None, episode_seed=1, max_attempts=3)
    monkeypatch.undo()
    assert isinstance(action_for("pushed left"), PushLeft)


def test_unknown_names_fail_at_once_with_the_valid_ones() -> None:
    with pytest.raises(ValueError, match="unknown object 'spoon'.*apple"):
        TabletopEnv(SMALL_WORLD, interactions=[("pushed left", "red", "spoon")])
    with pytest.raises(ValueError, match="unknown colour 'pink'"):
        TabletopEnv(SMALL_WORLD, interactions=[("pushed left", "pink", "cup")])
    with pytest.raises(ValueError, match="unknown action 'kicked'"):
        TabletopEnv(SMALL_WORLD, interactions=[("kicked", "red", "cup")])
    with pytest.raises(ValueError, match="unknown action 'dropped'.*picked up"):
        action_for("dropped")


@pytest.mark.long
def test_two_workers_in_a_parallel_env() -> None:
    make = functools.partial(TabletopEnv, SMALL_WORLD, [("pushed left", "yellow", "banana")], False, 40, 0)
    penv = ParallelEnv(2, make, mp_start_method="spawn")
    try:
        penv.set_seed(3)
        rollout = penv.rollout(6, ScriptedController(SMALL_WORLD), break_when_any_done=False)
        assert rollout.shape == (2, 6)
        assert rollout["next", "pixels"].shape[-3:] == (54, 96, 3)
        assert (rollout["next", "joints"][:, -1] != rollout["joints"][:, 0]).any(dim=-1).all()  # both arms moved
    finally:
        penv.close()


def test_every_object_colour_and_action_is_accepted() -> None:
    env = TabletopEnv(SMALL_WORLD)
    assert len(env.interactions) == len(ACTIONS) * len(COLOURS) * len(OBJECT_WORDS)


def test_placement_draws_again_when_the_first_objects_leave_no_room() -> None:
    """A banana near the middle can leave no spot for a book in the small play area (seed 245:
    the V2 grid's generation stopped on such an episode); all objects are then drawn again. A
    placement found in the first round is the one placement always gave."""
    world, objects = WorldConfig(), [("banana", "yellow"), ("book", "red")]
    assert _place_in_order(np.random.default_rng(245), world, objects, gap=0.04, tries=200) is None
    banana, book = sample_placements(np.random.default_rng(245), world, objects)
    assert world.play_x[0] <= book.x <= world.play_x[1] and world.play_y[0] <= book.y <= world.play_y[1]
    radii = object_geometry("banana").footprint_radius + object_geometry("book").footprint_radius
    assert np.hypot(banana.x - book.x, banana.y - book.y) >= radii + 0.04
    assert sample_placements(np.random.default_rng(0), world, objects) == \
        _place_in_order(np.random.default_rng(0), world, objects, gap=0.04, tries=200)
    cramped = dataclasses.replace(world, play_x=(0.2, 0.22), play_y=(0.0, 0.02))
    with pytest.raises(RuntimeError, match=r"could not place yellow banana, red book .* too small for them"):
        sample_placements(np.random.default_rng(0), cramped, objects)
