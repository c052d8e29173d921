"""The ROBOTIS OpenManipulator-P arm, built in SAPIEN from its published kinematics.

Six revolute joints with the URDF's parent->child offsets, axes and limits, simple capsule
links, and a two-finger parallel gripper whose state is not one of the six joint readings.
The arm moves only through joint drives; ``ArmKinematics`` gives the damped-least-squares IK
the scripted controller plans with, on a physics-only copy so it works in any process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mmlang.sim.arm import ARM_JOINTS, FINGER_DEPTH, FINGER_LENGTH, FINGER_MIN_GAP, FINGER_THICKNESS, FINGER_TRAVEL, N_ARM_JOINTS, TCP_OFFSET
from mmlang.sim.engine import sapien

LINK_COLOUR = (0.55, 0.57, 0.6, 1.0)
JOINT_COLOUR = (0.15, 0.15, 0.17, 1.0)

# The joint frame's x axis is the rotation axis; these rotations put x onto y or z.
_AXIS_QUAT = {
    "x": [1.0, 0.0, 0.0, 0.0],
    "y": [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)],
    "z": [math.cos(math.pi / 4), 0.0, -math.sin(math.pi / 4), 0.0],
}


@dataclass(frozen=True)
class DriveGains:
    """PD gains of the joint drives; stiff enough to track scripted targets within a frame."""

    arm_stiffness: float = 2000.0
    arm_damping: float = 200.0
    arm_force_limit: float = 200.0
    finger_stiffness: float = 2000.0
    finger_damping: float = 100.0
    finger_force_limit: float = 20.0


def _capsule_between(builder, start: np.ndarray, end: np.ndarray, radius: float, material) -> None:
    """Add a visual capsule from ``start`` to ``end`` (link frame), the arm's link geometry."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    direction = end - start
    length = float(np.linalg.norm(direction))
    if length < 1e-6:
        return
    x = direction / length
    # Quaternion rotating +x onto the segment direction.
    axis = np.cross([1.0, 0.0, 0.0], x)
    s = np.linalg.norm(axis)
    c = float(x[0])
    if s < 1e-9:
        quat = [1.0, 0.0, 0.0, 0.0] if c > 0 else [0.0, 0.0, 0.0, 1.0]
    else:
        angle = math.atan2(s, c)
        axis = axis / s
        quat = [math.cos(angle / 2), *(math.sin(angle / 2) * axis)]
    pose = sapien.Pose((start + end) / 2, quat)
    builder.add_capsule_visual(pose, radius, length / 2, material)


def build_arm(scene: sapien.Scene, base_pose: sapien.Pose, gains: DriveGains = DriveGains(),
              visual: bool = True) -> sapien.physx.PhysxArticulation:
    """Build the arm fixed at ``base_pose``; only the gripper has collision shapes.

    The upper links never touch objects in the scripted motions, and leaving them without
    collision keeps self-collision out of the physics; they get explicit mass and inertia.
    """
    builder = scene.create_articulation_builder()
    link_mat = sapien.render.RenderMaterial(base_color=LINK_COLOUR) if visual else None
    joint_mat = sapien.render.RenderMaterial(base_color=JOINT_COLOUR) if visual else None

    base = builder.create_link_builder()
    base.set_name("base")
    if visual:
        base.add_cylinder_visual(sapien.Pose([0, 0, 0.03], _AXIS_QUAT["z"]), 0.06, 0.03, joint_mat)
        _capsule_between(base, [0, 0, 0.0], [0, 0, 0.126], 0.04, link_mat)

    palm_x = TCP_OFFSET - FINGER_LENGTH / 2 - 0.01
    parent = base
    offsets = [np.array(offset) for offset, *_ in ARM_JOINTS] + [np.array([palm_x - 0.01, 0, 0])]
    for i, (offset, axis, low, high) in enumerate(ARM_JOINTS):
        link = builder.create_link_builder(parent)
        link.set_name(f"link{i + 1}")
        link.set_joint_name(f"joint{i + 1}")
        link.set_joint_properties(
            "revolute", limits=[[low, high]],
            pose_in_parent=sapien.Pose(offset, _AXIS_QUAT[axis]),
            pose_in_child=sapien.Pose([0, 0, 0], _AXIS_QUAT[axis]),
            friction=0.0, damping=0.0,
        )
        link.set_mass_and_inertia(0.5, sapien.Pose(), [1e-3, 1e-3, 1e-3])
        if visual:
            link.add_sphere_visual(sapien.Pose(), 0.035 if i < 3 else 0.03, joint_mat)
            _capsule_between(link, np.zeros(3), offsets[i + 1], 0.03 if i < 3 else 0.024, link_mat)
        parent = link

    flange = parent
    half_span = FINGER_MIN_GAP / 2 + FINGER_TRAVEL + FINGER_THICKNESS
    flange.add_box_collision(sapien.Pose([palm_x, 0, 0]), [0.01, half_span, FINGER_DEPTH / 2])
    if visual:
        flange.add_box_visual(sapien.Pose([palm_x, 0, 0]), [0.01, half_span, FINGER_DEPTH / 2], joint_mat)

    finger_material = scene.create_physical_material(static_friction=2.0, dynamic_friction=2.0, restitution=0.0)
    for side, name in ((1.0, "left_finger"), (-1.0, "right_finger")):
        finger = builder.create_link_builder(flange)
        finger.set_name(name)
        finger.set_joint_name(f"{name}_joint")
        # Prismatic along the flange's y axis (outward for this finger), 0 = closed.
        direction = [math.cos(math.pi / 4), 0.0, 0.0, side * math.sin(math.pi / 4)]
        finger.set_joint_properties(
            "prismatic", limits=[[0.0, FINGER_TRAVEL]],
            pose_in_parent=sapien.Pose([TCP_OFFSET, side * (FINGER_MIN_GAP / 2 + FINGER_THICKNESS / 2), 0], direction),
            pose_in_child=sapien.Pose([0, 0, 0], direction),
        )
        pad = sapien.Pose([0, 0, 0])
        half = [FINGER_LENGTH / 2, FINGER_THICKNESS / 2, FINGER_DEPTH / 2]
        finger.add_box_collision(pad, half, material=finger_material)
        if visual:
            finger.add_box_visual(pad, half, joint_mat)
        finger.set_mass_and_inertia(0.05, sapien.Pose(), [1e-5, 1e-5, 1e-5])

    robot = builder.build(fix_root_link=True)
    robot.set_name("open_manipulator_p")
    robot.set_root_pose(base_pose)
    for link in robot.links:
        link.disable_gravity = True
    for i, joint in enumerate(robot.active_joints):
        if i < N_ARM_JOINTS:
            joint.set_drive_properties(gains.arm_stiffness, gains.arm_damping, gains.arm_force_limit)
        else:
            joint.set_drive_properties(gains.finger_stiffness, gains.finger_damping, gains.finger_force_limit)
    return robot


def finger_targets(openings: np.ndarray) -> np.ndarray:
    """Per-finger prismatic targets for gaps of ``openings`` metres between the pads."""
    return np.clip((np.asarray(openings, float) - FINGER_MIN_GAP) / 2, 0.0, FINGER_TRAVEL)


def finger_target(opening: float) -> float:
    """Per-finger prismatic target for a gap of ``opening`` metres between the pads."""
    return float(finger_targets(opening))


def top_down_tcp(position: np.ndarray, yaw: float) -> sapien.Pose:
    """Tool pose pointing straight down with the fingers closing along world ``yaw``."""
    # Flange x (the tool axis) -> world -z; flange y (the closing axis) -> (cos yaw, sin yaw, 0).
    down = sapien.Pose(q=[math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])
    turn = sapien.Pose(q=[math.cos((yaw - math.pi / 2) / 2), 0.0, 0.0, math.sin((yaw - math.pi / 2) / 2)])
    return sapien.Pose(np.asarray(position, float), (turn * down).q)


class IKError(RuntimeError):
    """A waypoint the arm cannot reach within tolerance; the episode is retried elsewhere."""


class ArmKinematics:
    """Damped-least-squares IK on a physics-only copy of the arm (no renderer needed).

    Waypoints are solved in small Cartesian steps, each warm-started from the previous
    solution, because single cold solves with the study's damping (0.5) and iteration cap (99)
    stop millimetres to centimetres short.
    """

    damping = 0.5
    max_iterations = 99
    position_tolerance = 0.004
    step_length = 0.01

    def __init__(self) -> None:
        self._scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
        self._robot = build_arm(self._scene, sapien.Pose(), visual=False)
        self._model = self._robot.create_pinocchio_model()
        self._flange = N_ARM_JOINTS
        self._mask = np.array([True] * N_ARM_JOINTS + [False] * (self._robot.dof - N_ARM_JOINTS))

    def tcp_pose(self, arm_q: np.ndarray) -> sapien.Pose:
        """Tool pose (base frame) at arm joint angles ``arm_q`` (radians)."""
        self._model.compute_forward_kinematics(self._full(arm_q))
        return self._model.get_link_pose(self._flange) * sapien.Pose([TCP_OFFSET, 0, 0])

    def solve(self, tcp: sapien.Pose, arm_q: np.ndarray) -> np.ndarray:
        """Arm joint angles placing the tool at ``tcp``, starting from ``arm_q``."""
        start = self.tcp_pose(arm_q)
        n_steps = max(1, math.ceil(np.linalg.norm(tcp.p - start.p) / self.step_length))
        q = self._full(arm_q)
        for k in range(1, n_steps + 1):
            goal = _interpolate(start, tcp, k / n_steps) * sapien.Pose([-TCP_OFFSET, 0, 0])
            q, _, _ = self._model.compute_inverse_kinematics(
                self._flange, goal, initial_qpos=q, active_qmask=self._mask, eps=1e-5,
                max_iterations=self.max_iterations, dt=1.0, damp=self.damping)
        error = float(np.linalg.norm(self.tcp_pose(q[:N_ARM_JOINTS]).p - tcp.p))
        if error > self.position_tolerance:
            raise IKError(f"tool target {np.round(tcp.p, 3)} missed by {error * 1000:.1f} mm")
        return np.asarray(q[:N_ARM_JOINTS], dtype=np.float64)

    def _full(self, arm_q: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(arm_q, float), np.zeros(self._robot.dof - N_ARM_JOINTS)])


def _interpolate(a: sapien.Pose, b: sapien.Pose, t: float) -> sapien.Pose:
    """Linear position, spherical orientation interpolation between two poses."""
    qa, qb = np.asarray(a.q, float), np.asarray(b.q, float)
    if np.dot(qa, qb) < 0:
        qb = -qb
    dot = float(np.clip(np.dot(qa, qb), -1.0, 1.0))
    theta = math.acos(dot)
    if theta < 1e-6:
        q = qb
    else:
        q = (math.sin((1 - t) * theta) * qa + math.sin(t * theta) * qb) / math.sin(theta)
    return sapien.Pose((1 - t) * np.asarray(a.p) + t * np.asarray(b.p), q / np.linalg.norm(q))
