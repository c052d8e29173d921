"""The SAPIEN tabletop world.

Only ``engine`` and the modules built on it (``objects``, ``robot``, ``tabletop``) import
SAPIEN. ``world`` (the settings that describe a world), ``arm`` (the arm's published numbers)
and ``vulkan`` (which driver renders) are plain, so the data and model sides use them without
starting a simulator.
"""
