"""mmlang: multimodal language learning from simulation, and when it generalizes."""

from omegaconf import OmegaConf

from mmlang.files import PROJECT_ROOT

__version__ = "0.1.0"

# ``${mmlang.root:}`` in the configs: the project's root, where relative paths are anchored.
OmegaConf.register_new_resolver("mmlang.root", lambda: str(PROJECT_ROOT), replace=True)
