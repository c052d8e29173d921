"""The tabletop world: table, arm, camera and the objects of one interaction.

A ``Tabletop`` is cheap to build (about 3 ms once the renderer has compiled its shaders, which
happens once per process, see ``keep_render_device``), so the environment builds a fresh one
per episode.
Physics runs at ``physics_hz``; one call to ``advance`` is one camera frame at ``fps``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from transforms3d.quaternions import mat2quat

from mmlang.sim.engine import sapien
from mmlang.sim.vulkan import quiet_driver_stderr
from mmlang.sim.actors import build_object_actor
from mmlang.sim.objects import object_geometry
from mmlang.sim.arm import FINGER_MIN_GAP, N_ARM_JOINTS
from mmlang.sim.robot import build_arm, finger_target, finger_targets
from mmlang.sim.world import WorldConfig

TABLE_COLOUR = (0.42, 0.42, 0.44, 1.0)
FLOOR_COLOUR = (0.25, 0.25, 0.27, 1.0)
WALL_COLOUR = (0.62, 0.66, 0.72, 1.0)


@functools.cache
def keep_render_device() -> sapien.render.RenderSystem:
    """A render system held for the life of the process. SAPIEN drops its Vulkan device, and
    with it the compiled shaders, when the last render system goes; without this every new
    environment (one per generated split) paid the ~12 s SwiftShader compile again. The
    driver's start-up noise on stderr is dropped."""
    with quiet_driver_stderr():
        return sapien.render.RenderSystem()


@dataclass(frozen=True)
class Placement:
    """One object on the table: what it is, its paint, and where it lies (x, y, yaw)."""

    name: str
    colour: str
    x: float
    y: float
    yaw: float


def sample_placements(rng: np.random.Generator, world: WorldConfig, objects: list[tuple[str, str]],
                      gap: float = 0.04, tries: int = 200, restarts: int = 50) -> list[Placement]:
    """Random non-overlapping positions and yaws in the play area for ``(name, colour)`` pairs.

    The first object is the acted-on one; the others keep ``gap`` metres of free table
    between their footprints and it, so a distractor never overlaps or blocks the grasp.
    Objects are drawn in order, each up to ``tries`` times; the ones already placed can leave
    no room (a banana in the middle of the play area), so then all are drawn again, up to
    ``restarts`` times. The first round draws exactly as placement always did, so every
    episode that was placed in one round keeps its placement.
    """
    for _ in range(restarts):
        placed = _place_in_order(rng, world, objects, gap, tries)
        if placed is not None:
            return placed
    names = ", ".join(f"{colour} {name}" for name, colour in objects)
    raise RuntimeError(f"could not place {names} without overlap ({restarts} rounds of {tries} tries each); "
                       f"the play area {world.play_x} x {world.play_y} is too small for them")


def _place_in_order(rng: np.random.Generator, world: WorldConfig, objects: list[tuple[str, str]], gap: float,
                    tries: int) -> list[Placement] | None:
    """One round of ``sample_placements``; None when an object found no free spot."""
    placed: list[tuple[Placement, float]] = []
    for name, colour in objects:
        radius = object_geometry(name).footprint_radius
        for _ in range(tries):
            x, y = rng.uniform(*world.play_x), rng.uniform(*world.play_y)
            if all(math.hypot(x - p.x, y - p.y) >= radius + r + gap for p, r in placed):
                placed.append((Placement(name, colour, x, y, float(rng.uniform(-math.pi, math.pi))), radius))
                break
        else:
            return None
    return [p for p, _ in placed]


def camera_pose(position: np.ndarray, target: np.ndarray) -> sapien.Pose:
    """Camera pose (x forward, y left, z up) at ``position`` looking at ``target``."""
    forward = target - position
    forward /= np.linalg.norm(forward)
    left = np.cross([0.0, 0.0, 1.0], forward)
    left /= np.linalg.norm(left)
    up = np.cross(forward, left)
    rotation = np.stack([forward, left, up], axis=1)
    return sapien.Pose(position, mat2quat(rotation))


class Tabletop:
    """The simulated world of the study, stepped frame by frame by drive targets."""

    def __init__(self, config: WorldConfig = WorldConfig()) -> None:
        self.config = config
        keep_render_device()
        sapien.render.set_camera_shader_dir(config.camera.shader)
        self.scene = sapien.Scene()
        self.scene.set_timestep(1.0 / config.physics_hz)
        self._build_room()
        self.robot = build_arm(self.scene, sapien.Pose([0.0, 0.0, 0.0]))
        self._arm_joints = self.robot.active_joints[:N_ARM_JOINTS]
        self._finger_joints = self.robot.active_joints[N_ARM_JOINTS:]
        self._finger_links = [j.child_link for j in self._finger_joints]
        self._target = np.zeros(N_ARM_JOINTS)
        self._opening = 0.0
        cam = config.camera
        self.camera = self.scene.add_camera("front", cam.width, cam.height, math.radians(cam.fovy_deg), 0.05, 5.0)
        self.camera.entity.set_pose(camera_pose(np.array(cam.position, float), np.array(cam.look_at, float)))
        self.objects: list[sapien.Entity] = []
        #: The last picture and the poses of every entity it was rendered from (see ``submit_picture``).
        self._picture: tuple[np.ndarray, np.ndarray] | None = None
        #: The picture asked for by ``submit_picture`` and not yet collected: its poses, and
        #: whether the renderer is drawing it (False: the last picture is reused). None when none is.
        self._pending: tuple[np.ndarray, bool] | None = None

    def _build_room(self) -> None:
        scene, cfg = self.scene, self.config
        scene.set_ambient_light([0.45, 0.45, 0.45])
        scene.add_directional_light([-0.3, 0.2, -1.0], [0.75, 0.75, 0.75])
        scene.add_ground(-0.75, render_material=sapien.render.RenderMaterial(base_color=FLOOR_COLOUR))
        table = scene.create_actor_builder()
        hx, hy = cfg.table_half_size
        half = [hx, hy, 0.375]
        pose = sapien.Pose([cfg.table_centre_x, 0.0, -0.375])
        table.add_box_collision(pose, half, material=scene.create_physical_material(0.6, 0.5, 0.0))
        table.add_box_visual(pose, half, sapien.render.RenderMaterial(base_color=TABLE_COLOUR))
        self.table = table.build_static(name="table")
        wall = scene.create_actor_builder()
        wall.add_box_visual(sapien.Pose([cfg.table_centre_x - hx - 0.3, 0.0, 0.5]), [0.02, 2.0, 1.5],
                            sapien.render.RenderMaterial(base_color=WALL_COLOUR))
        wall.build_static(name="wall")

    # --- episode set-up -------------------------------------------------------------------
    def set_objects(self, placements: list[Placement]) -> list[sapien.Entity]:
        """Replace the objects on the table by ``placements`` (resting on the surface)."""
        for entity in self.objects:
            self.scene.remove_entity(entity)
        self.objects = []
        for p in placements:
            entity = build_object_actor(self.scene, p.name, p.colour)
            entity.set_pose(sapien.Pose([p.x, p.y, 0.001], [math.cos(p.yaw / 2), 0, 0, math.sin(p.yaw / 2)]))
            self.objects.append(entity)
        return self.objects

    def reset_arm(self, arm_q: np.ndarray, opening: float) -> None:
        """Put the arm at rest at ``arm_q`` with the gripper ``opening`` metres wide."""
        fingers = finger_target(opening)
        self.robot.set_qpos(np.concatenate([arm_q, [fingers, fingers]]).astype(np.float32))
        self.robot.set_qvel(np.zeros(self.robot.dof, dtype=np.float32))
        self._target, self._opening = np.asarray(arm_q, float).copy(), opening
        self._apply_targets(self._target, opening)

    def settle(self, seconds: float) -> None:
        """Run physics without moving the targets, so objects come to rest before recording."""
        for _ in range(max(1, round(seconds * self.config.physics_hz))):
            self.scene.step()

    # --- stepping ------------------------------------------------------------------------
    def advance(self, arm_target: np.ndarray, opening: float) -> None:
        """Simulate one camera frame, ramping the drive targets linearly to the new ones."""
        arm_target = np.asarray(arm_target, float)
        n = self.config.substeps
        if opening == self._opening and np.array_equal(arm_target, self._target):
            for _ in range(n):  # the drives already hold these targets: nothing to ramp
                self.scene.step()
            return
        ramp = np.arange(1, n + 1)[:, None] / n
        arm = (self._target + ramp * (arm_target - self._target)).tolist()
        fingers = finger_targets(self._opening + ramp[:, 0] * (opening - self._opening)).tolist()
        for arm_q, finger in zip(arm, fingers):
            for joint, q in zip(self._arm_joints, arm_q):
                joint.set_drive_target(q)
            for joint in self._finger_joints:
                joint.set_drive_target(finger)
            self.scene.step()
        self._target, self._opening = arm_target.copy(), float(opening)

    def hold(self) -> None:
        """Simulate one camera frame with the drive targets unchanged."""
        self.advance(self._target, self._opening)

    def _apply_targets(self, arm_q: np.ndarray, opening: float) -> None:
        for joint, q in zip(self._arm_joints, arm_q):
            joint.set_drive_target(float(q))
        fingers = finger_target(opening)
        for joint in self._finger_joints:
            joint.set_drive_target(fingers)

    def render(self) -> np.ndarray:
        """The camera picture of the current state as uint8 RGB, height x width x 3."""
        self.submit_picture()
        return self.collect_picture()

    def submit_picture(self) -> None:
        """Start rendering the current state and return at once: the renderer draws on its own
        threads while the caller simulates on (``collect_picture`` waits for the picture).

        A picture depends only on the entities' poses (camera, lights and materials are fixed
        per world), so a frame in which nothing moved, as while the teacher speaks over a scene
        at rest (4-5 frames of an episode), reuses the last picture instead of rendering it
        again: the same bytes, about 8 ms saved each at 128x72 on lavapipe.
        """
        if self._pending is not None:
            raise RuntimeError("a picture is already being rendered; collect_picture() it first")
        poses = np.array([[*e.pose.p, *e.pose.q] for e in self.scene.entities], dtype=np.float32)
        drawing = self._picture is None or not np.array_equal(poses, self._picture[0])
        self._pending = (poses, drawing)
        if drawing:
            self.scene.update_render()
            self.camera.take_picture()

    def __del__(self) -> None:
        # A picture still being drawn uses this scene's buffers: freeing the scene under it
        # crashes the renderer, so a world dropped mid-episode waits for its last picture.
        if getattr(self, "_pending", None) is not None:
            self.collect_picture()

    @property
    def picture_pending(self) -> bool:
        """Whether a submitted picture has not been collected yet."""
        return self._pending is not None

    def collect_picture(self) -> np.ndarray:
        """The picture started by the last ``submit_picture``, waiting for it if need be."""
        if self._pending is None:
            raise RuntimeError("no picture is being rendered; submit_picture() first")
        (poses, drawing), self._pending = self._pending, None
        if drawing:
            rgba = self.camera.get_picture("Color")
            self._picture = (poses, (np.clip(rgba[..., :3], 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8))
        return self._picture[1].copy()

    # --- readings --------------------------------------------------------------------------
    def arm_angles(self) -> np.ndarray:
        """The six arm joint angles in radians (the gripper is not among them)."""
        return np.asarray(self.robot.get_qpos()[:N_ARM_JOINTS], dtype=np.float64)

    def gripper_opening(self) -> float:
        """Distance between the finger pads in metres."""
        return float(FINGER_MIN_GAP + self.robot.get_qpos()[N_ARM_JOINTS:].sum())

    def object_poses(self) -> np.ndarray:
        """Pose (x, y, z, qw, qx, qy, qz) of each object, in placement order."""
        return np.array([np.concatenate([e.pose.p, e.pose.q]) for e in self.objects], dtype=np.float64)

    def object_speed(self, index: int) -> float:
        body = self.objects[index].find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        return float(np.linalg.norm(body.linear_velocity))

    def gripper_contacts(self, index: int) -> int:
        """Number of fingers touching object ``index``: 2 means it is held between them."""
        body = self.objects[index].find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)
        touching = set()
        for contact in self.scene.get_contacts():
            bodies = {contact.bodies[0], contact.bodies[1]}
            if body not in bodies or not any(abs(p.impulse).sum() > 1e-7 for p in contact.points):
                continue
            for i, finger in enumerate(self._finger_links):
                if finger in bodies:
                    touching.add(i)
        return len(touching)
