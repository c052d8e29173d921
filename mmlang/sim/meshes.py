"""Mesh primitives the object builders compose: convex hulls, frustums, boxes, solids of
revolution, tubes of balls and spherical decals (``trimesh`` only, no simulator).

PhysX collides dynamic bodies only through convex shapes, so every primitive but the decal
is a closed convex mesh (or, for ``revolved``, one meant to collide as its hull).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence

import numpy as np
import trimesh


def bounds(meshes: Iterable[trimesh.Trimesh]) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest corner of the axis-aligned box around ``meshes``."""
    vertices = np.concatenate([m.vertices for m in meshes])
    return vertices.min(axis=0), vertices.max(axis=0)


def hull(points: np.ndarray) -> trimesh.Trimesh:
    """Convex hull of a point cloud: the building block of every convex part."""
    return trimesh.convex.convex_hull(np.asarray(points, float))


def _circle(radius: float, z: float, sections: int = 32) -> np.ndarray:
    angles = np.linspace(0.0, 2.0 * math.pi, sections, endpoint=False)
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.full(sections, z)])


def frustum(radius_bottom: float, radius_top: float, z0: float, z1: float, sections: int = 32) -> trimesh.Trimesh:
    """Upright cylinder (equal radii), truncated cone, or cone (``radius_top`` 0) on the z axis."""
    return hull(np.vstack([_circle(radius_bottom, z0, sections), _circle(max(radius_top, 1e-5), z1, sections)]))


def box(size: Sequence[float], centre: Sequence[float]) -> trimesh.Trimesh:
    """Axis-aligned box of ``size`` (x, y, z) around ``centre``."""
    return trimesh.creation.box(extents=size, transform=trimesh.transformations.translation_matrix(centre))


def revolved(profile: np.ndarray, sections: int = 40) -> trimesh.Trimesh:
    """Surface of revolution about z of a (radius, z) profile running from the axis to the axis."""
    return trimesh.creation.revolve(np.asarray(profile, float), sections=sections)


@functools.cache
def _unit_sphere_points(subdivisions: int) -> np.ndarray:
    return trimesh.creation.icosphere(subdivisions=subdivisions).vertices


def tube(
    centres: np.ndarray, radii: Sequence[float], z_scale: float = 1.0, closed: bool = False
) -> list[trimesh.Trimesh]:
    """Convex segments along a curve: the hull of each pair of neighbouring balls.

    Neighbouring segments share a ball, so the chain is gap-free at any bend; ``z_scale``
    stretches the balls vertically (below 1: a banana that does not roll; above 1: a ring
    tall enough for the fingers); ``closed`` joins the last ball to the first.
    """
    sphere = _unit_sphere_points(2) * np.array([1.0, 1.0, z_scale])
    balls = [np.asarray(c, float) + r * sphere for c, r in zip(centres, radii, strict=True)]
    pairs = list(zip(balls, balls[1:] + balls[:1] if closed else balls[1:]))
    return [hull(np.vstack(pair)) for pair in pairs]


def sphere_polygon_decal(
    centre: np.ndarray, corner_dirs: np.ndarray, corner_dist: float, radius: float
) -> trimesh.Trimesh:
    """A spherical polygon decal on a ball of about ``radius``, centred on unit ``centre``.

    The corners lie ``corner_dist`` from the centre towards the unit tangent ``corner_dirs``
    in the tangent plane at distance 1 (gnomonic projection); the fan is subdivided and pushed
    onto the sphere of ``radius``.
    """
    vertices = np.vstack([centre, centre + corner_dist * corner_dirs])
    n = len(corner_dirs)
    faces = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)])
    for _ in range(3):
        vertices, faces = trimesh.remesh.subdivide(vertices, faces)
    vertices = radius * vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    decal = trimesh.Trimesh(vertices, faces)
    inward = np.einsum("ij,ij->i", decal.face_normals, decal.triangles_center) < 0
    decal.faces[inward] = decal.faces[inward][:, ::-1]
    return decal
