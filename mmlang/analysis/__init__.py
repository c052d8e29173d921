"""Analysis of trained networks: their free-running state recorded frame by frame
(``states``), linear probes of it and a factorization score (``probes``), pictures
(``figures``), and the whole of ``tools/analyze.py`` (``pipeline``); docs/analysis.md."""

from mmlang.analysis.pipeline import analyze
from mmlang.analysis.probes import SlotProbe, factorization
from mmlang.analysis.states import PHASES, Recording, phase_masks, record

__all__ = ["PHASES", "Recording", "SlotProbe", "analyze", "factorization", "phase_masks", "record"]
