"""What a world is, as plain settings: the camera, timing and table geometry of the tabletop.

No SAPIEN here: datasets are addressed by these settings, so the data side (and anything that
only reads datasets) can describe a world without starting a simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class CameraConfig:
    """The study's camera: in front of the table, facing the arm, tilted slightly down.

    Framed on the play area: everything a push can reach (y = +-0.27 m) and a lifted object
    stay in view while a 5 cm object spans 8 px even at 128x72 (a wider 48 deg view gave 5.6
    px, too few for the small-scale runs to tell the objects apart).
    """

    width: int = 398
    height: int = 224
    fovy_deg: float = 32.0
    position: tuple[float, float, float] = (0.86, 0.0, 0.46)
    look_at: tuple[float, float, float] = (0.23, 0.0, 0.10)
    shader: str = "minimal"


@dataclass(frozen=True)
class WorldConfig:
    """Timing and geometry of the world; the play area is where objects may be placed."""

    camera: CameraConfig = field(default_factory=CameraConfig)
    fps: float = 5.0
    physics_hz: float = 125.0
    play_x: tuple[float, float] = (0.20, 0.33)
    play_y: tuple[float, float] = (-0.13, 0.13)
    table_half_size: tuple[float, float] = (0.5, 0.6)
    table_centre_x: float = 0.2
    #: Tool position at rest between interactions (above the play area, fingers open).
    home_tool: tuple[float, float, float] = (0.20, 0.0, 0.20)
    home_opening: float = 0.06

    def __post_init__(self) -> None:
        if self.camera.width < 16 or self.camera.height < 16:
            raise ValueError(f"camera size {self.camera.width}x{self.camera.height} is too small; use at least 16x16")
        substeps = self.physics_hz / self.fps
        if abs(substeps - round(substeps)) > 1e-9 or substeps < 1:
            raise ValueError(f"physics_hz ({self.physics_hz}) must be a whole multiple of fps ({self.fps})")

    @property
    def substeps(self) -> int:
        return round(self.physics_hz / self.fps)

    @property
    def left_direction(self) -> np.ndarray:
        """Unit vector on the table pointing to the camera's left: the meaning of "left"."""
        forward = np.subtract(self.camera.look_at, self.camera.position)
        left = np.cross([0.0, 0.0, 1.0], forward)
        left[2] = 0.0
        return left / np.linalg.norm(left)
