"""The study's objects: names, sizes, paint colours as rendered, and physical behaviour.

Rendering uses one scene for the whole module (the first picture in a process compiles the
shaders, 10-25 s on SwiftShader); each case adds its actor, takes a picture and removes it.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from collections.abc import Iterator

import numpy as np
import pytest

from mmlang.language import COLOUR_WORDS, OBJECT_WORDS
from mmlang.sim.actors import build_object_actor
from mmlang.sim.engine import sapien
from mmlang.sim.objects import _BUILDERS, COLOURS, colour_rgb, object_geometry, object_names

#: The gripper opens about 8 cm; every object must fit between its fingers with room to spare.
MAX_GRASP_WIDTH = 0.055
#: Parts whose hull is knowingly larger than the part: the cup's open body collides as a
#: solid cylinder, which is what a gripper or pusher meets from outside.
OPEN_PARTS = {("cup", 0)}
#: The empty table's colour: dark enough for white objects, neutral so it adds no hue.
GROUND_GREY = 0.25
#: Images are gamma-encoded by the shader; chromaticities are compared in that space.
GAMMA = 1 / 2.2
#: Gamma-encoded brightness below which a pixel counts as black (no usable hue).
NEAR_BLACK = 0.25
TIMESTEP = 1 / 240


def _yaw_pose(x: float, y: float, z: float, yaw: float) -> sapien.Pose:
    return sapien.Pose([x, y, z], [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _body(entity: sapien.Entity) -> sapien.physx.PhysxRigidDynamicComponent:
    return entity.find_component_by_type(sapien.physx.PhysxRigidDynamicComponent)


def _centre_of_mass(entity: sapien.Entity) -> np.ndarray:
    return (entity.pose * _body(entity).cmass_local_pose).p


def _lowest_collision_z(entity: sapien.Entity) -> float:
    """Lowest world z of any collision-hull vertex of ``entity``."""
    pose = entity.pose.to_transformation_matrix()
    lowest = math.inf
    for shape in _body(entity).collision_shapes:
        transform = pose @ shape.local_pose.to_transformation_matrix()
        vertices = np.asarray(shape.get_vertices(), float)
        lowest = min(lowest, float((vertices @ transform[:3, :3].T + transform[:3, 3])[:, 2].min()))
    return lowest


def _chromaticity(rgb: np.ndarray) -> np.ndarray:
    rgb = np.asarray(rgb, float)
    return rgb / np.maximum(rgb.sum(axis=-1, keepdims=True), 1e-6)


# ----------------------------------------------------------------------------------------
# Geometry


def test_registry_holds_exactly_the_vocabulary_objects() -> None:
    assert object_names() == OBJECT_WORDS
    assert tuple(COLOURS) == COLOUR_WORDS
    assert COLOURS["yellow"] == (0.85, 0.85, 0.0) and COLOURS["brown"] == (0.5, 0.2, 0.0)


@pytest.mark.parametrize("name", OBJECT_WORDS)
def test_geometry_is_table_sized_graspable_and_near_convex(name: str) -> None:
    g = object_geometry(name)
    vertices = np.concatenate([p.vertices for p in g.parts])
    assert vertices[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert 0.04 <= max(g.extents[:2]) <= 0.10
    assert 0.012 <= g.height <= 0.09 and g.height == pytest.approx(vertices[:, 2].max())
    assert 0.0 < g.grasp_height < g.height
    assert 0.015 <= g.width_along_grasp <= MAX_GRASP_WIDTH
    assert g.footprint_radius == pytest.approx(np.hypot(vertices[:, 0], vertices[:, 1]).max())
    for i, part in enumerate(g.parts):
        assert part.is_winding_consistent and part.volume > 0, f"{name} part {i} is not a closed outward mesh"
        if (name, i) not in OPEN_PARTS:
            assert part.volume >= 0.93 * part.convex_hull.volume, f"{name} part {i} is far from convex"


def test_builders_are_deterministic() -> None:
    """Two fresh builds (bypassing the per-process cache) give identical meshes."""
    for name, builder in _BUILDERS.items():
        a, b = builder(), builder()
        meshes_a = a.parts + [m for m, _ in a.fixed_parts]
        meshes_b = b.parts + [m for m, _ in b.fixed_parts]
        for ma, mb in zip(meshes_a, meshes_b, strict=True):
            np.testing.assert_array_equal(ma.vertices, mb.vertices, err_msg=name)


def test_geometry_and_action_planning_import_no_simulator() -> None:
    """Planning needs only the shapes: ``mmlang.actions`` and ``mmlang.sim.objects`` load, and
    every action plans on every object, in a process that never imports SAPIEN."""
    code = (
        "import sys\n"
        "import numpy as np\n"
        "from mmlang.actions import Action, Target\n"
        "from mmlang.language import OBJECT_WORDS\n"
        "from mmlang.sim.objects import object_geometry\n"
        "for obj in OBJECT_WORDS:\n"
        "    target = Target(np.array([0.2, 0.0, 0.0]), 0.3, object_geometry(obj), np.array([0.0, 1.0, 0.0]))\n"
        "    for word, action in Action.registry.items():\n"
        "        assert len(action().plan(target)) >= 3, (word, obj)\n"
        "assert Action.registry\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'sapien' or m == 'mmlang.sim.engine'))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_unknown_names_fail_with_the_valid_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown object 'teapot'.*apple, banana, cup.*ring"):
        object_geometry("teapot")
    with pytest.raises(ValueError, match=r"unknown colour 'purple'.*red, green, blue, yellow, white, brown"):
        colour_rgb("purple")
    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    with pytest.raises(ValueError, match=r"unknown object 'teapot'.*valid objects: apple"):
        build_object_actor(scene, "teapot", "red")
    with pytest.raises(ValueError, match=r"unknown colour 'Red'.*valid colours: red"):
        build_object_actor(scene, "apple", "Red")


# ----------------------------------------------------------------------------------------
# Physics (physics-only scenes: no rendering needed)


@pytest.fixture()
def physics_scene() -> sapien.Scene:
    """A physics-only scene with a table plane as grippy as the tabletop's."""
    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    scene.set_timestep(TIMESTEP)
    ground = scene.create_actor_builder()
    # A plane's normal is its x axis: turn it to point up.
    ground.add_plane_collision(sapien.Pose(q=[0.7071068, 0.0, -0.7071068, 0.0]),
                               material=sapien.physx.PhysxMaterial(0.6, 0.5, 0.0))
    ground.build_static()
    return scene


def _simulate(scene: sapien.Scene, seconds: float) -> None:
    for _ in range(round(seconds / TIMESTEP)):
        scene.step()


@pytest.mark.parametrize("name", OBJECT_WORDS)
def test_dropped_object_comes_to_rest_on_the_table(physics_scene: sapien.Scene, name: str) -> None:
    """Dropped from 1 cm, each object lands, stays upright and stays put.

    The football too: its collision shape is an 80-face polyhedron, which settles on a face.
    """
    for yaw in (0.0, 1.1):
        entity = build_object_actor(physics_scene, name, "red", pose=_yaw_pose(0.0, 0.0, 0.01, yaw))
        mass = _body(entity).mass
        assert 0.005 <= mass <= 0.2, f"{name} weighs {mass * 1000:.0f} g"
        _simulate(physics_scene, 1.0)
        assert _lowest_collision_z(entity) == pytest.approx(0.0, abs=0.002)
        assert np.hypot(*entity.pose.p[:2]) < 0.03
        assert np.linalg.norm(_body(entity).linear_velocity) < 0.01
        if name != "football":
            assert entity.pose.to_transformation_matrix()[2, 2] > 0.95, f"{name} tipped over"
        entity.remove_from_scene()


@pytest.mark.parametrize("name", OBJECT_WORDS)
def test_pushed_object_slides_along_and_stops(physics_scene: sapien.Scene, name: str) -> None:
    """A finger-sized block sweeping 10 cm at 1.2 cm height moves each object and leaves it near
    where it stopped pushing (the football may roll on a little)."""
    entity = build_object_actor(physics_scene, name, "red", pose=_yaw_pose(0.0, 0.0, 0.0, 0.4))
    _simulate(physics_scene, 0.3)
    start = _centre_of_mass(entity)
    pusher_builder = physics_scene.create_actor_builder()
    pusher_builder.add_box_collision(half_size=[0.005, 0.03, 0.005])
    pusher = pusher_builder.build_kinematic()
    x0, speed, height = -0.07, 0.1, 0.012
    pusher.set_pose(sapien.Pose([x0, 0.0, height]))
    steps = round(1.0 / TIMESTEP)
    for k in range(1, steps + 1):
        _body(pusher).set_kinematic_target(sapien.Pose([x0 + speed * k * TIMESTEP, 0.0, height]))
        physics_scene.step()
    pushed = _centre_of_mass(entity)
    pusher.set_pose(sapien.Pose([0.0, 0.0, 1.0]))
    _simulate(physics_scene, 1.5)
    end = _centre_of_mass(entity)
    assert pushed[0] - start[0] > 0.04, f"{name} moved only {100 * (pushed[0] - start[0]):.1f} cm"
    assert np.linalg.norm(end[:2] - pushed[:2]) < 0.03
    assert abs(end[2] - start[2]) < 0.005, f"{name} ended up at a different height"


def test_rebuilding_an_actor_is_fast(physics_scene: sapien.Scene) -> None:
    for name in OBJECT_WORDS:  # first builds prepare the meshes
        build_object_actor(physics_scene, name, "red").remove_from_scene()
    start = time.perf_counter()
    for name in OBJECT_WORDS:
        build_object_actor(physics_scene, name, "blue").remove_from_scene()
    assert (time.perf_counter() - start) / len(OBJECT_WORDS) < 0.02


# ----------------------------------------------------------------------------------------
# Rendering


class RenderRig:
    """A grey table lit from above and a 96x96 camera 35 cm above it, looking straight down."""

    def __init__(self) -> None:
        self.scene = sapien.Scene()
        self.scene.set_ambient_light([0.5, 0.5, 0.5])
        self.scene.add_directional_light([0.3, 0.2, -1.0], [0.5, 0.5, 0.5])
        self.scene.add_ground(0.0, render_material=sapien.render.RenderMaterial(base_color=[GROUND_GREY] * 3 + [1.0]))
        self.camera = self.scene.add_camera("top", 96, 96, math.radians(35), 0.01, 2.0)
        # Camera x (forward) turned from world x to world -z.
        self.camera.entity.set_pose(sapien.Pose([0.0, 0.0, 0.35], [math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0]))
        self.empty = self.picture()

    def picture(self) -> np.ndarray:
        self.scene.update_render()
        self.camera.take_picture()
        return self.camera.get_picture("Color")[..., :3].astype(float)

    def object_pixels(self, name: str, colour: str) -> np.ndarray:
        """RGB of the pixels that change when the object is put on the table."""
        entity = build_object_actor(self.scene, name, colour, pose=_yaw_pose(0.0, 0.0, 0.0, 0.5))
        image = self.picture()
        entity.remove_from_scene()
        changed = np.abs(image - self.empty).max(axis=-1) > 0.05
        return image[changed]


@pytest.fixture(scope="module")
def rig() -> Iterator[RenderRig]:
    previous = sapien.render.get_camera_shader_dir()
    sapien.render.set_camera_shader_dir("minimal")
    yield RenderRig()
    sapien.render.set_camera_shader_dir(previous)


REFERENCE_CHROMA = {c: _chromaticity(np.power(rgb, GAMMA)) for c, rgb in COLOURS.items()}


@pytest.mark.parametrize("name", OBJECT_WORDS)
def test_object_renders_in_its_paint_colour(rig: RenderRig, name: str) -> None:
    """In every colour, the object's median chromaticity is nearest its paint's.

    Near-black pixels (the football's patches, shadowed spots) carry no hue and are left out.
    """
    for colour in COLOURS:
        pixels = rig.object_pixels(name, colour)
        assert len(pixels) >= 60, f"{colour} {name} covers only {len(pixels)} pixels"
        lit = pixels[pixels.max(axis=-1) > NEAR_BLACK]
        chroma = np.median(_chromaticity(lit), axis=0)
        nearest = min(REFERENCE_CHROMA, key=lambda c: np.linalg.norm(REFERENCE_CHROMA[c] - chroma))
        assert nearest == colour, f"{colour} {name} looks {nearest} (chromaticity {chroma.round(2)})"


def test_football_patches_stay_black(rig: RenderRig) -> None:
    pixels = rig.object_pixels("football", "yellow")
    black = (pixels.max(axis=-1) < NEAR_BLACK).mean()
    assert 0.1 < black < 0.5, f"{black:.0%} of the football is black"
