"""Scripted actions: each declares the teacher's word for it, plans tool waypoints from the
object's pose, and judges the physical outcome. Subclassing ``Action`` registers it."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mmlang.language import ACTION_WORDS
from mmlang.sim.objects import ObjectGeometry

#: Tool-centre height at which the arm travels between waypoints.
TRAVEL_HEIGHT = 0.14
#: Lowest tool-centre height: finger tips 8 mm above the table.
LOWEST_TCP = 0.033


@dataclass(frozen=True)
class Waypoint:
    """A tool target reached after ``seconds``: top-down, fingers closing along ``yaw``."""

    position: tuple[float, float, float]
    yaw: float
    opening: float
    seconds: float


@dataclass(frozen=True)
class Target:
    """What an action plans from: the object's pose and shape, and the camera's left."""

    position: np.ndarray  # object frame origin (its lowest point), metres
    yaw: float  # object yaw about the table normal
    geometry: ObjectGeometry
    left: np.ndarray  # unit vector on the table, the camera's left

    @property
    def grip_yaw(self) -> float:
        """Yaw that closes the fingers across the object, folded to the arm's comfortable half."""
        yaw = (self.yaw + self.geometry.grasp_yaw) % math.pi
        return yaw if yaw > 1e-9 else math.pi

    @property
    def grasp_height(self) -> float:
        """Tool-centre height for grasping: the object's grasp height, palm clear of its top."""
        g = self.geometry
        return max(g.grasp_height, g.height - 0.02, LOWEST_TCP)


@dataclass(frozen=True)
class Outcome:
    """The object's state as the action judges it."""

    position: np.ndarray
    fingers_touching: int
    speed: float
    on_table: bool


class Action(ABC):
    """One scripted action. Subclasses set ``word`` and are registered under it."""

    word: ClassVar[str]
    #: True when the episode starts with the object held above the table.
    starts_held: ClassVar[bool] = False
    registry: ClassVar[dict[str, type[Action]]] = {}

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if "word" in cls.__dict__:
            if cls.word not in ACTION_WORDS:
                raise ValueError(f"action word {cls.word!r} is not in the vocabulary's actions {ACTION_WORDS}")
            Action.registry[cls.word] = cls

    @abstractmethod
    def plan(self, target: Target) -> list[Waypoint]:
        """Tool waypoints from the arm's start to the end of the motion."""

    @abstractmethod
    def judge(self, before: Outcome, after: Outcome, target: Target) -> str | None:
        """None when the action did what its word says, else the reason it failed."""


def action_for(word: str) -> Action:
    """The registered action whose teacher word is ``word``."""
    import mmlang.actions  # noqa: F401  (registers the shipped actions)

    if word not in Action.registry:
        raise ValueError(f"unknown action {word!r}; valid actions: {', '.join(sorted(Action.registry))}")
    return Action.registry[word]()
