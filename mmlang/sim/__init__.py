"""The SAPIEN tabletop world.

Only ``engine`` and the modules built on it (``actors``, ``robot``, ``tabletop``) import
SAPIEN. ``world`` (the settings that describe a world), ``arm`` (the arm's published numbers),
``objects`` and ``meshes`` (the objects' shapes and colours) and ``vulkan`` (which driver
renders) are plain, so action planning and the data and model sides use them without
starting a simulator.
"""
