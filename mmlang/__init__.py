"""mmlang: multimodal language learning from simulation, and when it generalizes."""

__version__ = "0.1.0"
