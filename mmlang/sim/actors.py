"""The study's objects as SAPIEN actors: one convex collision shape per painted part, and
visual meshes in the paint colour (decorations in their own) unless the scene is physics-only.

The shapes come from ``mmlang.sim.objects``, which needs no simulator; this module adds the
physical material and the render meshes, and imports SAPIEN through ``mmlang.sim.engine``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import trimesh

from mmlang.sim.engine import sapien
from mmlang.sim.objects import RGB, colour_rgb, object_geometry

#: Solid plastic or wood: masses of about 10-90 g for these sizes.
DEFAULT_DENSITY = 800.0
#: Enough grip for a two-finger grasp of these light objects; more makes round or tall
#: objects tip over and climb the pusher when pushed instead of sliding.
DEFAULT_STATIC_FRICTION = 0.7
DEFAULT_DYNAMIC_FRICTION = 0.5
DEFAULT_RESTITUTION = 0.0

#: Faces meeting at more than this angle render with a hard edge, flatter ones smooth.
_HARD_EDGE_ANGLE = math.radians(30.0)


def build_object_actor(
    scene: sapien.Scene,
    name: str,
    colour: str,
    *,
    density: float = DEFAULT_DENSITY,
    static_friction: float = DEFAULT_STATIC_FRICTION,
    dynamic_friction: float = DEFAULT_DYNAMIC_FRICTION,
    restitution: float = DEFAULT_RESTITUTION,
    pose: sapien.Pose | None = None,
    actor_name: str | None = None,
) -> sapien.Entity:
    """Add object ``name`` painted ``colour`` to ``scene`` as a dynamic rigid body.

    One convex collision shape per part; visual meshes for parts and decorations, unless the
    scene is physics-only. Meshes are prepared once per object and process, so later builds
    take about a millisecond.
    """
    rgb = colour_rgb(colour)
    prepared = _prepared(name)
    physx_material = sapien.physx.PhysxMaterial(static_friction, dynamic_friction, restitution)

    body = sapien.physx.PhysxRigidDynamicComponent()
    for hull in prepared.hulls:
        shape = sapien.physx.PhysxCollisionShapeConvexMesh(hull, np.ones(3, np.float32), physx_material)
        shape.set_density(density)
        body.attach(shape)

    entity = sapien.Entity()
    entity.name = actor_name or f"{colour} {name}"
    entity.add_component(body)
    if _has_renderer(scene):
        entity.add_component(_render_body(prepared, rgb))
    entity.set_pose(pose or sapien.Pose())
    scene.add_entity(entity)
    return entity


# ----------------------------------------------------------------------------------------
# Mesh preparation for SAPIEN (cached per object)

_MeshArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class _Prepared:
    painted: _MeshArrays
    fixed: list[tuple[_MeshArrays, RGB]]
    hulls: list[np.ndarray]


@functools.cache
def _prepared(name: str) -> _Prepared:
    """Render arrays and collision hull points of an object, computed once per process.

    Parts of one colour are drawn as one mesh: a CPU renderer pays per draw, and the ring's
    twelve parts cost it twelve."""
    geometry = object_geometry(name)
    by_colour: dict[RGB, list[_MeshArrays]] = {}
    for mesh, rgb in geometry.fixed_parts:
        by_colour.setdefault(rgb, []).append(_mesh_arrays(mesh))
    return _Prepared(
        painted=_merged([_mesh_arrays(part) for part in geometry.parts]),
        fixed=[(_merged(meshes), rgb) for rgb, meshes in by_colour.items()],
        hulls=[np.asarray(part.convex_hull.vertices, np.float32) for part in geometry.parts],
    )


def _merged(meshes: list[_MeshArrays]) -> _MeshArrays:
    """One mesh of several: vertices stacked, each mesh's triangles shifted by the vertices before it."""
    offsets = np.cumsum([0] + [len(m[0]) for m in meshes[:-1]])
    return (
        np.concatenate([m[0] for m in meshes]),
        np.concatenate([m[1] + np.uint32(o) for m, o in zip(meshes, offsets)]),
        np.concatenate([m[2] for m in meshes]),
        np.concatenate([m[3] for m in meshes]),
    )


def _mesh_arrays(mesh: trimesh.Trimesh) -> _MeshArrays:
    """Vertices, triangles, normals and (unused) uvs, split at hard edges for shading."""
    shaded = trimesh.graph.smooth_shade(mesh, angle=_HARD_EDGE_ANGLE)
    vertices = np.asarray(shaded.vertices, np.float32)
    return (
        vertices,
        np.asarray(shaded.faces, np.uint32),
        np.asarray(shaded.vertex_normals, np.float32),
        np.zeros((len(vertices), 2), np.float32),
    )


def _has_renderer(scene: sapien.Scene) -> bool:
    try:
        scene.get_system("render")
    except RuntimeError:
        return False
    return True


def _render_body(prepared: _Prepared, rgb: RGB) -> sapien.render.RenderBodyComponent:
    """Visual meshes: parts in the paint colour, decorations in their own colours."""
    render = sapien.render.RenderBodyComponent()
    paint = sapien.render.RenderMaterial(base_color=[*rgb, 1.0])
    render.attach(_render_shape(prepared.painted, paint))
    for mesh, own_rgb in prepared.fixed:
        render.attach(_render_shape(mesh, sapien.render.RenderMaterial(base_color=[*own_rgb, 1.0])))
    return render


def _render_shape(mesh: _MeshArrays, material: sapien.render.RenderMaterial) -> sapien.render.RenderShapeTriangleMesh:
    return sapien.render.RenderShapeTriangleMesh(*mesh, material)
