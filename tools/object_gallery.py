"""Render the study's objects into one PNG contact sheet, to judge by eye whether each is recognisable.

Rows 1-3: each object close up (one colour each), then the football in all six colours.
Last row: all nine on the study's table as its 398x224 camera sees them (with the arm), and
the part of that frame the objects cover, enlarged pixel for pixel.

    python tools/object_gallery.py gallery.png [--shader default]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from mmlang.sim.engine import sapien
from mmlang.sim.actors import build_object_actor
from mmlang.sim.objects import COLOURS, object_names
from mmlang.sim.tabletop import Placement, Tabletop, camera_pose
from mmlang.sim.world import CameraConfig, WorldConfig

SHOWCASE_COLOURS = {
    "apple": "red",
    "banana": "yellow",
    "cup": "blue",
    "football": "white",
    "book": "brown",
    "pylon": "red",
    "bottle": "green",
    "star": "yellow",
    "ring": "red",
}


def make_scene() -> sapien.Scene:
    """A grey table top lit from the upper front left, as a tabletop camera would see it."""
    scene = sapien.Scene()
    scene.set_ambient_light([0.35, 0.35, 0.35])
    scene.add_directional_light([0.4, -0.3, -1.0], [0.75, 0.75, 0.75])
    scene.add_ground(0.0, render_material=sapien.render.RenderMaterial(base_color=[0.42, 0.40, 0.38, 1.0]))
    return scene


def render(scene: sapien.Scene, camera: sapien.render.RenderCameraComponent) -> np.ndarray:
    scene.update_render()
    camera.take_picture()
    return np.clip(camera.get_picture("Color")[..., :3], 0.0, 1.0)


def close_up(scene: sapien.Scene, camera: sapien.render.RenderCameraComponent, name: str, colour: str) -> np.ndarray:
    """One object at the origin, yawed so that the cup's handle and the banana's curve show."""
    actor = build_object_actor(scene, name, colour, pose=sapien.Pose(q=_yaw_quat(math.radians(100))))
    image = render(scene, camera)
    actor.remove_from_scene()
    return image


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def study_frame(shader: str) -> tuple[np.ndarray, np.ndarray]:
    """All nine objects in a 3x3 grid around the play area, in the study's camera frame.

    Returns the frame and its crop around the objects (found as the pixels they change).
    """
    tabletop = Tabletop(WorldConfig(camera=CameraConfig(shader=shader)))
    empty = tabletop.render()
    colours = list(COLOURS)
    tabletop.set_objects([
        Placement(name, colours[i % len(colours)], 0.14 + 0.11 * (i // 3), 0.15 * (1 - i % 3), 0.7 * i)
        for i, name in enumerate(object_names())
    ])
    frame = tabletop.render()
    rows, cols = np.nonzero(np.abs(frame.astype(int) - empty).max(axis=-1) > 8)
    crop = frame[max(rows.min() - 4, 0) : rows.max() + 5, max(cols.min() - 4, 0) : cols.max() + 5]
    return frame, crop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", type=Path, help="PNG file to write")
    parser.add_argument("--shader", default=CameraConfig.shader, help="SAPIEN camera shader (minimal, default)")
    args = parser.parse_args()
    matplotlib.use("Agg")

    sapien.render.set_camera_shader_dir(args.shader)
    scene = make_scene()
    camera = scene.add_camera("close", 240, 180, math.radians(40), 0.01, 10.0)
    camera.entity.set_pose(camera_pose(np.array([-0.19, -0.06, 0.16]), np.array([0.0, 0.0, 0.025])))

    tiles = [(f"{c} {n}", close_up(scene, camera, n, c)) for n, c in SHOWCASE_COLOURS.items()]
    tiles += [(f"{c} football", close_up(scene, camera, "football", c)) for c in COLOURS]
    frame, crop = study_frame(args.shader)

    cols = 6
    rows = math.ceil(len(tiles) / cols) + 2
    fig = plt.figure(figsize=(cols * 2.4, rows * 1.9), dpi=110)
    grid = fig.add_gridspec(rows, cols)
    for k, (title, image) in enumerate(tiles):
        ax = fig.add_subplot(grid[k // cols, k % cols])
        ax.imshow(image)
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    ax = fig.add_subplot(grid[rows - 2 :, : cols // 2])
    ax.imshow(frame, interpolation="nearest")
    ax.set_title(f"study camera {frame.shape[1]}x{frame.shape[0]}, shader {args.shader}", fontsize=9)
    ax.axis("off")
    ax = fig.add_subplot(grid[rows - 2 :, cols // 2 :])
    ax.imshow(crop, interpolation="nearest")
    ax.set_title(f"the objects' {crop.shape[1]}x{crop.shape[0]} pixels of that frame, enlarged", fontsize=9)
    ax.axis("off")
    fig.tight_layout()
    args.output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.output)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
