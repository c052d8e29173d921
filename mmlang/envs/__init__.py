"""torchrl environments over the tabletop world, and the scripted controller that drives them."""

from mmlang.envs.scripted import ScriptedController
from mmlang.envs.tabletop_env import TabletopEnv

__all__ = ["ScriptedController", "TabletopEnv"]
