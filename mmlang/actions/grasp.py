"""Picking up and putting down: the two-finger grasp across the object's narrow axis."""

from __future__ import annotations

from mmlang.actions.base import TRAVEL_HEIGHT, Action, Outcome, Target, Waypoint

#: How far the fingers open beyond the object before closing on it.
CLEARANCE = 0.03
#: Closing aims the fingers fully shut: they stop on the object and the drives' force
#: limit sets the grip, whatever the object's width at the grasp height.
CLOSED = 0.0
#: Height of the object's base above the table when it counts as lifted / carried.
LIFT = 0.05
CARRY_HEIGHT = 0.09


def grasp_opening(target: Target) -> float:
    return target.geometry.width_along_grasp + CLEARANCE


class PickUp(Action):
    word = "picked up"

    def plan(self, target: Target) -> list[Waypoint]:
        x, y = target.position[:2]
        yaw, h = target.grip_yaw, target.grasp_height
        wide, tight = grasp_opening(target), CLOSED
        return [
            Waypoint((x, y, TRAVEL_HEIGHT), yaw, wide, 1.2),
            Waypoint((x, y, h), yaw, wide, 0.8),
            Waypoint((x, y, h), yaw, tight, 0.6),
            Waypoint((x, y, h + CARRY_HEIGHT), yaw, tight, 1.0),
        ]

    def judge(self, before: Outcome, after: Outcome, target: Target) -> str | None:
        lift = float(after.position[2] - before.position[2])
        if lift < LIFT:
            return f"object lifted {lift * 100:.1f} cm (< {LIFT * 100:.0f} cm)"
        if after.fingers_touching < 2:
            return "object not held between both fingers"
        return None


class PutDown(Action):
    word = "put down"
    starts_held = True

    def plan(self, target: Target) -> list[Waypoint]:
        x, y = target.position[:2]
        yaw, h = target.grip_yaw, target.grasp_height
        tight, wide = CLOSED, grasp_opening(target)
        return [
            Waypoint((x, y, h + 0.004), yaw, tight, 1.2),
            Waypoint((x, y, h + 0.004), yaw, wide, 0.6),
            Waypoint((x, y, TRAVEL_HEIGHT), yaw, wide, 0.8),
        ]

    def judge(self, before: Outcome, after: Outcome, target: Target) -> str | None:
        if before.position[2] < LIFT or before.fingers_touching < 2:
            return "object was not held above the table at the start"
        if not after.on_table:
            return "object left the table"
        if after.position[2] > 0.01:
            return f"object base {after.position[2] * 100:.1f} cm above the table, not resting"
        if after.fingers_touching:
            return "object still touching the gripper"
        if after.speed > 0.05:
            return f"object still moving at {after.speed:.2f} m/s"
        return None
