"""The tabletop as a torchrl environment: one episode is one described interaction.

Reset places the objects (and, for "put down", the object in the gripper) from the episode's
seed; each step is one camera frame. The policy signals the end of its motion with
``motion_done``; the teacher then speaks the sentence, one word per 0.5 s, and the episode
ends after the last word, with the action's physical outcome in ``success``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from mmlang.actions import Outcome, action_for
from mmlang.actions.grasp import PickUp
from mmlang.envs.scripted import joint_trajectory, target_from_state
from mmlang.keys import (
    DISTRACTOR,
    EPISODE_SEED,
    FRAME,
    GRIPPER,
    INTERACTION,
    JOINTS,
    OBJECT_POSE,
    PIXELS,
    PREVIOUS_PIXELS,
    SUCCESS,
    WORD,
)
from mmlang.language import (
    NA,
    OBJECT_WORDS,
    VOCABULARY,
    Appearance,
    Interaction,
    distractor_from_ids,
    distractor_ids,
    sentence_ids,
    speech_schedule,
)
from mmlang.sim.arm import ARM_JOINTS, JOINT_LIMITS_DEG, MAX_OPENING
from mmlang.sim.objects import COLOURS, object_names
from mmlang.sim.robot import ArmKinematics, IKError, top_down_tcp
from mmlang.sim.tabletop import Tabletop, sample_placements
from mmlang.sim.world import WorldConfig

log = logging.getLogger(__name__)



def _validated(interaction: Sequence[str] | Sequence[int]) -> Interaction:
    """The interaction (words or word ids), checked against the vocabulary, the scripted
    actions and the object meshes."""
    checked = Interaction.of(interaction)  # raises with the valid words
    action_for(checked.action)
    if checked.obj not in object_names():
        raise ValueError(f"no mesh builder for object {checked.obj!r}; objects with meshes: {', '.join(object_names())}")
    return checked


class TabletopEnv(EnvBase):
    """Scripted-interaction episodes in the SAPIEN tabletop, with torchrl specs.

    Args:
        world: camera, timing and table geometry.
        interactions: (action, colour, object) word triples drawn from when a reset does not
            name one; ``None`` allows every combination.
        distractor: whether episodes drawn by the env show a second object.
        max_frames: safety limit on an episode's length.
        seed: seed of the env's own draws (``set_seed`` changes it).
        overlap_rendering: draw each frame while the policy and the physics of the next frame
            run (the renderer has its own threads). A step then returns the previous frame's
            picture as ``previous_pixels`` instead of ``pixels`` (zeros after a reset) and
            ``final_pixels()`` gives the last frame's: the same bytes, later. Recording uses
            it (``mmlang.envs.recording``); keep the default for a policy that looks.

    Specs:
        observation (one camera frame; key names in ``mmlang.keys``):
            pixels ``Bounded`` uint8 ``[H, W, 3]``; joints ``Bounded`` float32 ``[6]``, the
            six joint readings in degrees within the arm's limits (the study's unit, stored
            as is in every dataset); gripper ``Unbounded`` ``[1]``, finger-pad gap in metres;
            word ``Categorical(21)``, the teacher's word this frame (n/a while the arm moves);
            interaction ``Categorical(21)`` ``[3]`` and distractor ``Categorical(21)`` ``[2]``
            (n/a, n/a for none), word ids; frame, episode_seed ``Unbounded`` int64;
            object_pose ``Unbounded`` ``[2, 7]`` (position, quaternion wxyz; zeros when absent);
            success ``Binary`` ``[1]``, the action's judged outcome once the sentence ends.
        action: action ``Bounded`` float32 ``[7]``, the six joint drive targets in radians
            (the unit of SAPIEN's drives and of the IK) and the gripper opening in metres;
            motion_done ``Binary`` ``[1]``, the policy's signal that its motion is over.
        reward: ``[1]``, 1.0 from the frame the interaction is judged a success.
        done: done = terminated (the sentence was spoken) or truncated (``max_frames``).

    Examples:
        >>> from mmlang.envs import ScriptedController, TabletopEnv
        >>> from mmlang.sim.world import CameraConfig, WorldConfig
        >>> world = WorldConfig(camera=CameraConfig(width=64, height=36))
        >>> env = TabletopEnv(world, interactions=[("pushed left", "red", "ring")])
        >>> rollout = env.rollout(env.max_frames, ScriptedController(world), break_when_any_done=True)
        >>> rollout["next", "pixels"].shape[-3:]
        torch.Size([36, 64, 3])
        >>> bool(rollout[-1]["next", "terminated"]), bool(rollout[-1]["next", "success"])
        (True, True)
    """

    def __init__(self, world: WorldConfig | None = None, interactions: Sequence[Sequence[str]] | None = None,
                 distractor: bool = False, max_frames: int = 64, seed: int = 0,
                 overlap_rendering: bool = False) -> None:
        super().__init__(device="cpu", batch_size=torch.Size([]))
        self.world = world or WorldConfig()
        if interactions is None:
            interactions = [(a, c, o) for a in ("pushed left", "pushed right", "picked up", "put down")
                            for c in COLOURS for o in OBJECT_WORDS]
        self.interactions = [_validated(i) for i in interactions]
        if not self.interactions:
            raise ValueError("interactions is empty; give at least one (action, colour, object) triple")
        self.distractor = distractor
        self.max_frames = max_frames
        self.overlap_rendering = overlap_rendering
        self.tabletop: Tabletop | None = None  # rebuilt by every reset
        self.kinematics = ArmKinematics()
        self.home_q = self.kinematics.solve(top_down_tcp(self.world.home_tool, np.pi / 2),
                                            np.array([0.0, 0.3, 0.6, 0.0, 1.0, 0.0]))
        self._rng = np.random.default_rng(seed)
        self._make_specs()

    # --- specs ---------------------------------------------------------------------------
    def _make_specs(self) -> None:
        cam = self.world.camera
        n_words = len(VOCABULARY)
        # The command is in the simulator's units (radians, metres); the readings in the study's (degrees).
        lows = torch.tensor([lo for *_, lo, _ in ARM_JOINTS] + [0.0], dtype=torch.float32)
        highs = torch.tensor([hi for *_, hi in ARM_JOINTS] + [MAX_OPENING], dtype=torch.float32)
        limits_deg = torch.tensor(JOINT_LIMITS_DEG, dtype=torch.float32)
        self.observation_spec = Composite({
            self.pixels_key: Bounded(0, 255, shape=(cam.height, cam.width, 3), dtype=torch.uint8),
            JOINTS: Bounded(limits_deg[:, 0], limits_deg[:, 1], shape=(len(ARM_JOINTS),), dtype=torch.float32),
            GRIPPER: Unbounded(shape=(1,), dtype=torch.float32),
            WORD: Categorical(n_words, shape=(), dtype=torch.int64),
            FRAME: Unbounded(shape=(), dtype=torch.int64),
            INTERACTION: Categorical(n_words, shape=(3,), dtype=torch.int64),
            DISTRACTOR: Categorical(n_words, shape=(2,), dtype=torch.int64),
            OBJECT_POSE: Unbounded(shape=(2, 7), dtype=torch.float32),
            EPISODE_SEED: Unbounded(shape=(), dtype=torch.int64),
            SUCCESS: Binary(n=1, shape=(1,), dtype=torch.bool),
        })
        self.action_spec = Composite(
            action=Bounded(lows, highs, shape=(len(ARM_JOINTS) + 1,), dtype=torch.float32),
            motion_done=Binary(n=1, shape=(1,), dtype=torch.bool),
        )
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32)
        flag = Binary(n=1, shape=(1,), dtype=torch.bool)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone())

    @property
    def pixels_key(self) -> str:
        """Where a step's picture is: ``previous_pixels`` when rendering overlaps, else ``pixels``."""
        return PREVIOUS_PIXELS if self.overlap_rendering else PIXELS

    def final_pixels(self) -> torch.Tensor:
        """The episode's last picture when rendering overlaps (waits for it; once per episode)."""
        if not self.overlap_rendering:
            raise RuntimeError("final_pixels() is for overlap_rendering=True; the steps already returned every picture")
        return torch.from_numpy(self.tabletop.collect_picture())

    # --- episodes ------------------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)

    def _draw_episode(self) -> tuple[Interaction, Appearance | None, int]:
        interaction = self.interactions[self._rng.integers(len(self.interactions))]
        distractor = None
        if self.distractor:
            while distractor is None or distractor == interaction[1:]:
                distractor = (str(self._rng.choice(list(COLOURS))), str(self._rng.choice(OBJECT_WORDS)))
        return interaction, distractor, int(self._rng.integers(2**62))

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        if tensordict is not None and "interaction" in tensordict.keys():
            interaction = _validated(tensordict[INTERACTION].tolist())
            distractor = distractor_from_ids(tensordict.get(DISTRACTOR, torch.tensor([NA, NA])).tolist())
            seed = int(tensordict.get(EPISODE_SEED, torch.tensor(0)))
        else:
            interaction, distractor, seed = self._draw_episode()
        return self.start_episode(interaction, distractor, seed)

    def start_episode(self, interaction: Sequence[str], distractor: Appearance | None,
                      episode_seed: int) -> TensorDictBase:
        """Set the world up for one interaction; everything random derives from ``episode_seed``."""
        action_word, colour, obj = _validated(interaction)
        rng = np.random.default_rng(episode_seed)
        objects = [(obj, colour)] + ([(distractor[1], distractor[0])] if distractor else [])
        placements = sample_placements(rng, self.world, objects)
        # A fresh world per episode (about 3 ms): PhysX keeps state across removed actors, and
        # an episode's bytes must not depend on the episodes simulated before it.
        self.tabletop = Tabletop(self.world)
        self.tabletop.set_objects(placements)
        self.tabletop.reset_arm(self.home_q, self.world.home_opening)
        self._action = action_for(action_word)
        self.tabletop.settle(0.2)
        if self._action.starts_held:
            self._pick_up_unrecorded(obj)
        self._interaction = interaction
        self._ids = torch.tensor(sentence_ids(action_word, colour, obj), dtype=torch.int64)
        self._distractor_ids = torch.tensor(distractor_ids(distractor), dtype=torch.int64)
        self._seed = episode_seed
        self._frame = 0
        self._speech: list[int] = []
        self._before = self._outcome()
        self._success = False
        self.failure_reason: str | None = None
        return self._observe(NA)

    def _pick_up_unrecorded(self, obj: str) -> None:
        """Start "put down" with the object held above its spot, by really picking it up first
        (simulated, not recorded); if that grasp fails, the put-down is judged a failure."""
        target = target_from_state(self.tabletop.object_poses()[0], obj, self.world.left_direction)
        try:
            arm, openings = joint_trajectory(PickUp().plan(target), self.home_q, self.world.home_opening,
                                             self.world.fps, self.kinematics)
        except IKError:
            return
        for q, opening in zip(arm, openings):
            self.tabletop.advance(q, float(opening))
        self.tabletop.settle(0.2)

    def _outcome(self) -> Outcome:
        pose = self.tabletop.object_poses()[0]
        cfg = self.world
        on_table = (pose[2] > -0.02 and abs(pose[0] - cfg.table_centre_x) < cfg.table_half_size[0]
                    and abs(pose[1]) < cfg.table_half_size[1])
        return Outcome(position=pose[:3], fingers_touching=self.tabletop.gripper_contacts(0),
                       speed=self.tabletop.object_speed(0), on_table=bool(on_table))

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        command = tensordict["action"].double().numpy()
        self._frame += 1
        if self._speech:
            self.tabletop.hold()
            word = self._speech.pop(0)
            finished = not self._speech
        else:
            self.tabletop.advance(command[:6], float(command[6]))
            word = NA
            if bool(tensordict["motion_done"].item()):
                self._speech = speech_schedule(self.world.fps, self._ids.tolist())
            finished = False
        truncated = self._frame >= self.max_frames
        if finished:
            position = self.tabletop.object_poses()[0]
            target = target_from_state(position, self._interaction[2], self.world.left_direction)
            self.failure_reason = self._action.judge(self._before, self._outcome(), target)
            self._success = self.failure_reason is None
            if self.failure_reason:
                log.debug("episode %d %s failed: %s", self._seed, " ".join(self._interaction), self.failure_reason)
        out = self._observe(word)
        out.set("reward", torch.tensor([float(self._success)]))
        out.set("terminated", torch.tensor([finished]))
        out.set("truncated", torch.tensor([truncated]))
        out.set("done", torch.tensor([finished or truncated]))
        return out

    def _observe(self, word: int) -> TensorDictBase:
        tt = self.tabletop
        poses = np.zeros((2, 7), dtype=np.float32)
        object_poses = tt.object_poses()
        poses[: len(object_poses)] = object_poses
        if not self.overlap_rendering:
            pixels = tt.render()
        else:
            cam = self.world.camera
            pixels = tt.collect_picture() if tt.picture_pending else np.zeros((cam.height, cam.width, 3), np.uint8)
            tt.submit_picture()
        return TensorDict({
            self.pixels_key: torch.from_numpy(pixels),
            JOINTS: torch.from_numpy(np.degrees(tt.arm_angles()).astype(np.float32)),
            GRIPPER: torch.tensor([tt.gripper_opening()], dtype=torch.float32),
            WORD: torch.tensor(word, dtype=torch.int64),
            FRAME: torch.tensor(self._frame, dtype=torch.int64),
            INTERACTION: self._ids.clone(),
            DISTRACTOR: self._distractor_ids.clone(),
            OBJECT_POSE: torch.from_numpy(poses),
            EPISODE_SEED: torch.tensor(self._seed, dtype=torch.int64),
            SUCCESS: torch.tensor([self._success]),
        }, batch_size=[])
