"""The SAPIEN tabletop world. Importing this package selects the Vulkan driver first."""

from mmlang.sim.vulkan import RENDERER  # noqa: F401  (must run before sapien is imported)

import sapien  # noqa: E402
import sapien.physx  # noqa: E402,F401
import sapien.render  # noqa: E402,F401

__all__ = ["RENDERER", "sapien"]
