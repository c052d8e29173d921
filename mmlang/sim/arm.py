"""The ROBOTIS OpenManipulator-P's published kinematics and gripper geometry, as plain numbers.

No SAPIEN here: the simulator builds the arm from these (``robot.py``), the environment's specs
bound its commands and readings with them, and the joint encoder scales the readings by the
same limits, so each number is written once.

Units: the simulator and the env's action work in radians (what SAPIEN's joint drives and the
IK take); the env's ``joints`` observation, and so every dataset, holds degrees, the unit of
the study's joint readings.
"""

from __future__ import annotations

import math

#: (offset parent->child in metres, rotation axis, lower limit, upper limit), from the URDF.
ARM_JOINTS: tuple[tuple[tuple[float, float, float], str, float, float], ...] = (
    ((0.0, 0.0, 0.126), "z", -math.pi, math.pi),
    ((0.0, 0.069, 0.033), "y", -math.pi / 2, math.pi / 2),
    ((0.030, -0.0115, 0.264), "y", -math.pi / 2, 3 * math.pi / 4),
    ((0.195, -0.0575, 0.030), "x", -math.pi, math.pi),
    ((0.063, 0.045, 0.0), "y", -math.pi / 2, math.pi / 2),
    ((0.123, -0.045, 0.0), "x", -math.pi, math.pi),
)
N_ARM_JOINTS = len(ARM_JOINTS)

#: Tool centre point (between the finger pads) along the flange's x axis.
TCP_OFFSET = 0.115
FINGER_LENGTH = 0.05
FINGER_THICKNESS = 0.008
FINGER_DEPTH = 0.022
#: Per-finger travel: 0 = closed (pads 1 cm apart), max = open (about 9 cm apart).
FINGER_TRAVEL = 0.04
FINGER_MIN_GAP = 0.01

#: Widest gap between the finger pads (metres): the gripper command's upper bound.
MAX_OPENING = FINGER_MIN_GAP + 2 * FINGER_TRAVEL

#: Each joint's (lower, upper) limit in degrees, the unit of the recorded joint readings.
JOINT_LIMITS_DEG: tuple[tuple[float, float], ...] = tuple((math.degrees(lo), math.degrees(hi))
                                                         for *_, lo, hi in ARM_JOINTS)
