"""mmlang: multimodal language learning from simulation, and when it generalizes."""

from importlib import metadata

from mmlang import kernels

kernels.pin()  # before anything loads torch: its CPU kernels are chosen once (mmlang/kernels.py)

from mmlang import resolvers  # noqa: E402

__version__ = metadata.version("mmlang")

resolvers.register()
