"""The scripted controller: a torchrl policy that plans an interaction from the privileged
object state on an episode's first frame and then replays the joint targets frame by frame."""

from __future__ import annotations

import math

import numpy as np
import torch
from tensordict import TensorDictBase

from mmlang.actions import Action, Target, Waypoint, action_for
from mmlang.keys import FRAME, GRIPPER, INTERACTION, JOINTS, OBJECT_POSE
from mmlang.language import VOCABULARY
from mmlang.sim.objects import object_geometry
from mmlang.sim.robot import ArmKinematics, IKError, top_down_tcp
from mmlang.sim.world import WorldConfig


def target_from_state(object_pose: np.ndarray, object_word: str, left: np.ndarray) -> Target:
    """The action's view of the object from its pose (x, y, z, qw, qx, qy, qz)."""
    w, x, y, z = object_pose[3:7]
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return Target(position=np.asarray(object_pose[:3], float), yaw=yaw,
                  geometry=object_geometry(object_word), left=left)


def joint_trajectory(waypoints: list[Waypoint], start_q: np.ndarray, start_opening: float, fps: float,
                     kinematics: ArmKinematics) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame arm joint targets (radians) and gripper openings along ``waypoints``.

    Each waypoint's segment gets ``ceil(seconds * fps)`` frames; every frame's tool pose is
    interpolated linearly and solved by IK warm-started from the previous frame.
    Raises ``IKError`` when a pose is out of reach.
    """
    q = np.asarray(start_q, float)
    tool = kinematics.tcp_pose(q).p
    opening = start_opening
    targets, openings = [], []
    for wp in waypoints:
        n = max(1, math.ceil(round(wp.seconds * fps, 6)))
        goal = np.asarray(wp.position, float)
        for k in range(1, n + 1):
            t = k / n
            q = kinematics.solve(top_down_tcp(tool + t * (goal - tool), wp.yaw), q)
            targets.append(q)
            openings.append(opening + t * (wp.opening - opening))
        tool, opening = goal, wp.opening
    return np.stack(targets), np.asarray(openings)


class ScriptedController:
    """Policy for ``env.rollout``: writes ``action`` (6 joint targets + opening) and
    ``motion_done``. Works on unbatched and batched TensorDicts (one plan per env)."""

    def __init__(self, world: WorldConfig | None = None) -> None:
        self.world = world or WorldConfig()
        self.kinematics = ArmKinematics()
        self._plans: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def plan(self, action: Action, target: Target, start_q: np.ndarray,
             start_opening: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint targets and openings for one interaction, or a one-frame hold when unreachable
        (the env then judges the unmoved object a failure and the episode is retried)."""
        try:
            return joint_trajectory(action.plan(target), start_q, start_opening, self.world.fps, self.kinematics)
        except IKError:
            return start_q[None, :], np.array([start_opening])

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        flat = td.reshape(-1)
        actions = torch.zeros(flat.shape[0], 7, dtype=torch.float32)
        done = torch.zeros(flat.shape[0], 1, dtype=torch.bool)
        for b in range(flat.shape[0]):
            frame = int(flat[FRAME][b])
            if frame == 0 or b not in self._plans:
                interaction = flat[INTERACTION][b].tolist()
                target = target_from_state(flat[OBJECT_POSE][b, 0].double().numpy(), VOCABULARY[interaction[2]],
                                           self.world.left_direction)
                start_q = np.radians(flat[JOINTS][b].double().numpy())
                self._plans[b] = self.plan(action_for(VOCABULARY[interaction[0]]), target, start_q,
                                           float(flat[GRIPPER][b, 0]))
            arm, opening = self._plans[b]
            i = min(frame, len(arm) - 1)
            actions[b, :6] = torch.from_numpy(arm[i])
            actions[b, 6] = float(opening[i])
            done[b] = frame >= len(arm) - 1
        td.set("action", actions.reshape(*td.shape, 7))
        td.set("motion_done", done.reshape(*td.shape, 1))
        return td
