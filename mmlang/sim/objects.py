"""The study's nine tabletop objects and six paint colours, as geometry: no simulator here,
so action planning and the data side use the shapes without importing SAPIEN
(``mmlang.sim.actors`` builds them as SAPIEN actors).

Each object is a small list of convex (or nearly convex) ``trimesh`` parts, because PhysX
collides dynamic bodies only through convex shapes: a part's collision shape is its convex
hull, so concave objects (ring, cup, banana, star) are split into convex pieces. Parts are
painted in the interaction's colour; ``fixed_parts`` are visual-only decorations that keep
their own colour, as the study's football keeps its black patches.

Geometry is in metres in the object's own frame: z up, lowest collision point at z = 0 (the
object rests on the table when its frame sits at table height), x/y origin at the point
between the gripper fingers when grasping. Objects are 4-10 cm across and every one can be
grasped across a horizontal axis of at most 5.5 cm (``width_along_grasp``).

Adding an object is one builder function decorated with ``@register_object(name)``, built
from the primitives of ``mmlang.sim.meshes``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

from mmlang.language import COLOUR_WORDS, OBJECT_WORDS
from mmlang.sim.meshes import bounds, box, frustum, hull, revolved, sphere_polygon_decal, tube

RGB = tuple[float, float, float]

#: The study's paint colours, RGB in 0..1, in vocabulary order.
COLOURS: dict[str, RGB] = {
    "red": (0.95, 0.0, 0.0),
    "green": (0.0, 0.95, 0.0),
    "blue": (0.0, 0.0, 0.95),
    "yellow": (0.85, 0.85, 0.0),
    "white": (0.95, 0.95, 0.95),
    "brown": (0.5, 0.2, 0.0),
}
assert tuple(COLOURS) == COLOUR_WORDS, "COLOURS must use the vocabulary's colour words"

#: Own colours of decorations (``fixed_parts``).
BLACK: RGB = (0.04, 0.04, 0.04)
PAGE_CREAM: RGB = (0.93, 0.90, 0.80)
STEM_BROWN: RGB = (0.30, 0.18, 0.06)
LEAF_GREEN: RGB = (0.20, 0.55, 0.12)
STRIPE_WHITE: RGB = (0.97, 0.97, 0.97)

#: Decorations sit this far outside the painted surface so they are never hidden by it.
_DECAL_OFFSET = 0.0004


@dataclass(frozen=True)
class ObjectGeometry:
    """One object's shape, in its own frame (metres, z up, lowest painted point at z = 0).

    Built by ``_finish``, which derives every field after ``grasp_height`` from the parts.
    """

    #: Painted parts, each convex or (the cup's open body) meant to collide as its hull.
    parts: list[trimesh.Trimesh]
    #: Visual-only decorations with their own colour.
    fixed_parts: list[tuple[trimesh.Trimesh, RGB]]
    #: Yaw (rad, object frame) of the horizontal axis along which the fingers close.
    grasp_yaw: float
    #: Height above the table of the finger centres when grasping.
    grasp_height: float
    #: Extent of the object along the grasp axis: how far the gripper must open to close on it.
    width_along_grasp: float
    #: Top of the painted parts above the table.
    height: float
    #: Radius about the frame's z axis of the circle on the table that holds the whole object.
    footprint_radius: float

    @property
    def extents(self) -> np.ndarray:
        """Size (x, y, z) of the axis-aligned box around the painted parts."""
        lo, hi = bounds(self.parts)
        return hi - lo


ObjectBuilder = Callable[[], ObjectGeometry]
_BUILDERS: dict[str, ObjectBuilder] = {}


def register_object(name: str) -> Callable[[ObjectBuilder], ObjectBuilder]:
    """Make a geometry builder available under ``name`` (an object word of the vocabulary)."""

    def decorate(builder: ObjectBuilder) -> ObjectBuilder:
        if name in _BUILDERS:
            raise ValueError(f"object {name!r} is registered twice")
        _BUILDERS[name] = builder
        return builder

    return decorate


def object_names() -> tuple[str, ...]:
    """Names of all registered objects."""
    return tuple(_BUILDERS)


def object_geometry(name: str) -> ObjectGeometry:
    """Geometry of object ``name``, built once per process and shared: treat it as read-only."""
    if name not in _BUILDERS:
        raise ValueError(f"unknown object {name!r}; valid objects: {', '.join(_BUILDERS)}")
    return _built(name)


@functools.cache
def _built(name: str) -> ObjectGeometry:
    return _BUILDERS[name]()


def colour_rgb(colour: str) -> RGB:
    """RGB of a colour word; unknown words fail with the list of valid ones."""
    if colour not in COLOURS:
        raise ValueError(f"unknown colour {colour!r}; valid colours: {', '.join(COLOURS)}")
    return COLOURS[colour]


def _finish(
    parts: list[trimesh.Trimesh],
    fixed_parts: list[tuple[trimesh.Trimesh, RGB]],
    grasp_yaw: float,
    grasp_height: float,
) -> ObjectGeometry:
    """Shift a built object so its lowest painted point is at z = 0 and measure its grasp width.

    ``grasp_height`` is given in the builder's coordinates and shifted with the object.
    """
    lowest = bounds(parts)[0][2]
    shift = trimesh.transformations.translation_matrix([0.0, 0.0, -lowest])
    for mesh in [*parts, *(m for m, _ in fixed_parts)]:
        mesh.apply_transform(shift)
    vertices = np.concatenate([m.vertices for m in parts])
    along = vertices @ np.array([math.cos(grasp_yaw), math.sin(grasp_yaw), 0.0])
    return ObjectGeometry(
        parts=parts,
        fixed_parts=fixed_parts,
        grasp_yaw=grasp_yaw,
        grasp_height=grasp_height - lowest,
        width_along_grasp=float(along.max() - along.min()),
        height=float(vertices[:, 2].max()),
        footprint_radius=float(np.hypot(vertices[:, 0], vertices[:, 1]).max()),
    )


# ----------------------------------------------------------------------------------------
# The nine objects. Sizes in metres; comments give the look each part is for.


@register_object("apple")
def _apple() -> ObjectGeometry:
    """Round body, wider at the shoulders, with a flat-ish bottom (so a push slides it rather
    than rolling it over), a dimple at the top, a stem and a leaf."""
    radius, base_radius, dimple_depth, dimple_width = 0.026, 0.014, 0.006, 0.008
    t = np.linspace(0.0, math.pi, 33)
    r = radius * np.sin(t) * (1.0 - 0.10 * np.cos(t))
    z = -0.95 * radius * np.cos(t) - dimple_depth * np.exp(-((r / dimple_width) ** 2)) * (t > math.pi / 2)
    base = np.flatnonzero(r >= base_radius)[0]
    r, z = np.concatenate([[0.0], r[base:]]), np.concatenate([[z[base]], z[base:]])
    body = revolved(np.column_stack([r, z]))
    top = z[-1]
    stem = tube(np.array([[0.0, 0.0, top - 0.002], [0.001, 0.0, top + 0.010]]), [0.0018, 0.0014])
    leaf = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    leaf.apply_transform(
        trimesh.transformations.concatenate_matrices(
            trimesh.transformations.translation_matrix([0.009, 0.002, top + 0.007]),
            trimesh.transformations.rotation_matrix(math.radians(-25), [0, 1, 0]),
            np.diag([0.009, 0.004, 0.0012, 1.0]),
        )
    )
    fixed = [(stem[0], STEM_BROWN), (leaf, LEAF_GREEN)]
    return _finish([body], fixed, grasp_yaw=0.0, grasp_height=0.0)


@register_object("banana")
def _banana() -> ObjectGeometry:
    """A curved, tapering chain of flattened balls lying on the table, with a stalk and dark tips."""
    arc_radius, half_angle, thickness, n = 0.065, math.radians(38), 0.0115, 11
    a = np.linspace(-half_angle, half_angle, n)
    centres = np.column_stack([arc_radius * np.sin(a), arc_radius * (1.0 - np.cos(a)), np.zeros(n)])
    radii = thickness * np.clip(1.0 - np.linspace(-1.0, 1.0, n) ** 4, 0.25, None) ** 0.7

    def beyond(end: int, distance: float, rise: float = 0.0) -> np.ndarray:
        """A point ``distance`` past an end of the curve, continuing its direction."""
        side = 1.0 if end == -1 else -1.0
        return centres[end] + distance * np.array([side * math.cos(half_angle), math.sin(half_angle), rise])

    stalk_end = beyond(-1, 0.011, rise=0.15)
    parts = tube(np.vstack([centres, stalk_end]), [*radii, 0.003], z_scale=0.85)
    tips = [
        tube(np.array([stalk_end, beyond(-1, 0.013, rise=0.15)]), [0.0033, 0.0033])[0],
        tube(np.array([beyond(0, 0.002), beyond(0, 0.005)]), [0.0036, 0.0026])[0],
    ]
    return _finish(parts, [(tip, STEM_BROWN) for tip in tips], grasp_yaw=math.pi / 2, grasp_height=0.0)


@register_object("cup")
def _cup() -> ObjectGeometry:
    """An open mug: a walled body (its hull, the collision shape, is a solid cylinder) and a handle."""
    radius, height, wall, base = 0.024, 0.058, 0.0035, 0.005
    body = revolved(
        np.array([[0.0, 0.0], [radius - 0.002, 0.0], [radius, 0.002], [radius, height],
                  [radius - wall, height], [radius - wall, base], [0.0, base]])
    )
    a = np.linspace(-1.35, 1.35, 6)
    handle_centres = np.column_stack([radius + 0.002 + 0.014 * np.cos(a), np.zeros_like(a), 0.031 + 0.017 * np.sin(a)])
    handle_centres[[0, -1], 0] -= 0.004
    handle = tube(handle_centres, [0.0042] * len(a))
    return _finish([body, *handle], [], grasp_yaw=math.pi / 2, grasp_height=0.035)


@register_object("football")
def _football() -> ObjectGeometry:
    """A ball with black pentagons at the twelve vertices of an icosahedron.

    The painted ball (and so its collision hull) is an 80-face geodesic polyhedron: it rolls
    when pushed but comes to rest within a few centimetres instead of rolling off the table.
    """
    radius = 0.026
    ball = trimesh.creation.icosphere(subdivisions=1, radius=radius)
    ico = trimesh.creation.icosahedron()
    ico.vertices /= np.linalg.norm(ico.vertices, axis=1, keepdims=True)
    patches = []
    for i, v in enumerate(ico.vertices):
        neighbours = ico.vertices[list(ico.vertex_neighbors[i])]
        tangents = neighbours - np.outer(neighbours @ v, v)
        tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
        ref = tangents[0]
        order = np.argsort(np.arctan2(tangents @ np.cross(v, ref), tangents @ ref))
        patches.append(sphere_polygon_decal(v, tangents[order], 0.33, radius + _DECAL_OFFSET))
    return _finish([ball], [(trimesh.util.concatenate(patches), BLACK)], grasp_yaw=0.0, grasp_height=0.0)


@register_object("book")
def _book() -> ObjectGeometry:
    """A closed book lying flat: painted covers and spine, cream page edges on three sides."""
    length, width, thickness, cover = 0.076, 0.052, 0.020, 0.0025
    block = box([length, width, thickness], [0.0, 0.0, thickness / 2])
    pages_height = thickness - 2 * cover
    skin = 2 * _DECAL_OFFSET
    z = thickness / 2
    pages = [
        box([skin, width - 2 * cover, pages_height], [length / 2 + _DECAL_OFFSET, 0.0, z]),
        box([skin, width - 2 * cover, pages_height], [-length / 2 - _DECAL_OFFSET, 0.0, z]),
        box([length - 2 * cover, skin, pages_height], [0.0, width / 2 + _DECAL_OFFSET, z]),
    ]
    return _finish([block], [(p, PAGE_CREAM) for p in pages], grasp_yaw=math.pi / 2, grasp_height=thickness / 2)


@register_object("pylon")
def _pylon() -> ObjectGeometry:
    """A traffic cone on a square base plate, with two white reflective bands."""
    plate, plate_h, radius, top_radius, height = 0.050, 0.005, 0.019, 0.0045, 0.072

    def cone_radius(z: float) -> float:
        return radius + (top_radius - radius) * (z - plate_h) / (height - plate_h)

    cone = frustum(radius, top_radius, plate_h, height)
    bands = [
        frustum(cone_radius(z0) + _DECAL_OFFSET, cone_radius(z1) + _DECAL_OFFSET, z0, z1)
        for z0, z1 in ((0.024, 0.032), (0.044, 0.051))
    ]
    parts = [box([plate, plate, plate_h], [0.0, 0.0, plate_h / 2]), cone]
    return _finish(parts, [(b, STRIPE_WHITE) for b in bands], grasp_yaw=0.0, grasp_height=0.036)


@register_object("bottle")
def _bottle() -> ObjectGeometry:
    """A standing bottle: round body with a shoulder, a neck and a wider cap."""
    radius, body_h, neck_r, neck_z = 0.020, 0.046, 0.0085, 0.064
    shoulder = np.linspace(0.0, math.pi / 2, 9)
    profile = np.vstack([
        [[0.0, 0.0], [radius - 0.002, 0.0], [radius, 0.002]],
        np.column_stack([neck_r + (radius - neck_r) * np.cos(shoulder), body_h + (neck_z - body_h) * np.sin(shoulder)]),
        [[0.0, neck_z]],
    ])
    body = revolved(profile)
    neck = frustum(neck_r, neck_r, neck_z - 0.002, 0.074)
    cap = frustum(0.0100, 0.0100, 0.073, 0.083)
    return _finish([body, neck, cap], [], grasp_yaw=0.0, grasp_height=0.030)


@register_object("star")
def _star() -> ObjectGeometry:
    """A chunky five-pointed star lying flat (tall enough at its tips for the fingers, which stop
    8 mm above the table); each point is a convex kite rising to a ridge."""
    outer, inner, tip_h, notch_h, centre_h = 0.028, 0.0125, 0.014, 0.016, 0.021
    parts = []
    for k in range(5):
        a = 2 * math.pi * k / 5
        tip = [outer * math.cos(a), outer * math.sin(a)]
        notches = [[inner * math.cos(a + s * math.pi / 5), inner * math.sin(a + s * math.pi / 5)] for s in (-1, 1)]
        top = [[*tip, tip_h], *([*n, notch_h] for n in notches), [0.0, 0.0, centre_h]]
        bottom = [[x, y, 0.0] for x, y, _ in top]
        parts.append(hull(np.array(top + bottom)))
    return _finish(parts, [], grasp_yaw=0.0, grasp_height=0.008)


@register_object("ring")
def _ring() -> ObjectGeometry:
    """A ring lying flat, as twelve tube segments around a circle; its cross-section is a
    little taller than wide so the fingers, which stop 8 mm above the table, find a hold."""
    major, minor, n = 0.020, 0.0068, 12
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    centres = np.column_stack([major * np.cos(a), major * np.sin(a), np.zeros(n)])
    return _finish(tube(centres, [minor] * n, z_scale=1.35, closed=True), [], grasp_yaw=0.0, grasp_height=0.0)


assert object_names() == OBJECT_WORDS, "registered objects must be the vocabulary's object words, in order"
