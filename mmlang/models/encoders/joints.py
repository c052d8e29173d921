"""Proprioception: the arm's six joint angles."""

from __future__ import annotations

import torch
from torch import Tensor

from mmlang.keys import JOINTS
from mmlang.models.encoders.base import Encoder
from mmlang.sim.arm import JOINT_LIMITS_DEG


class JointEncoder(Encoder):
    """The joint angles in degrees, mapped linearly so each joint's range becomes [-1, 1].

    No learned weights: the study feeds the raw joint vector; scaling only keeps the LSTM's
    inputs in the range of the other modalities. The ranges are the arm's joint limits
    (``mmlang.sim.arm``), the same numbers the simulator builds the arm with.
    """

    def __init__(self, key: str = JOINTS, ranges_deg: tuple[tuple[float, float], ...] = JOINT_LIMITS_DEG) -> None:
        super().__init__(in_keys=(key,), out_features=len(ranges_deg))
        ranges = torch.tensor(ranges_deg, dtype=torch.float32)
        self.register_buffer("centre", ranges.mean(dim=1), persistent=False)
        self.register_buffer("half_span", (ranges[:, 1] - ranges[:, 0]) / 2, persistent=False)

    def forward(self, joints: Tensor) -> Tensor:
        return (joints.float() - self.centre) / self.half_span
