"""SAPIEN, imported only once the Vulkan driver is chosen: the simulator's modules take it from here.

``import sapien`` creates no device yet, but the driver must be fixed (``VK_ICD_FILENAMES``)
before SAPIEN's first render system, so this module chooses it first.
"""

from mmlang.sim.vulkan import renderer

renderer()

import sapien  # noqa: E402
import sapien.physx  # noqa: E402,F401
import sapien.render  # noqa: E402,F401

__all__ = ["sapien"]
