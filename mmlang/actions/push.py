"""Pushing sideways, as seen by the camera: the closed fingers sweep through the object."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from mmlang.actions.base import LOWEST_TCP, TRAVEL_HEIGHT, Action, Outcome, Target, Waypoint

CLOSED = 0.0


class Push(Action):
    """Push along ``sign`` times the camera's left; the object must move at least ``min_shift``."""

    sign: ClassVar[float]
    push_distance = 0.10
    min_shift = 0.03
    approach_gap = 0.025

    def direction(self, target: Target) -> np.ndarray:
        return self.sign * target.left

    def plan(self, target: Target) -> list[Waypoint]:
        d = self.direction(target)
        yaw = math.atan2(d[1], d[0]) % math.pi
        r = target.geometry.footprint_radius
        start = target.position[:2] - d[:2] * (r + self.approach_gap)
        end = target.position[:2] + d[:2] * (self.push_distance - r)
        return [
            Waypoint((*start, TRAVEL_HEIGHT), yaw, CLOSED, 1.2),
            Waypoint((*start, LOWEST_TCP), yaw, CLOSED, 0.8),
            Waypoint((*end, LOWEST_TCP), yaw, CLOSED, 1.4),
            Waypoint((*end, TRAVEL_HEIGHT), yaw, CLOSED, 0.6),
        ]

    def judge(self, before: Outcome, after: Outcome, target: Target) -> str | None:
        shift = float(np.dot(after.position[:2] - before.position[:2], self.direction(target)[:2]))
        if not after.on_table:
            return "object left the table"
        if shift < self.min_shift:
            return f"object moved {shift * 100:.1f} cm the intended way (< {self.min_shift * 100:.0f} cm)"
        return None


class PushLeft(Push):
    word = "pushed left"
    sign = 1.0


class PushRight(Push):
    word = "pushed right"
    sign = -1.0
