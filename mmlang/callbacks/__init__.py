"""Lightning callbacks of the study: the final report over every evaluated set, and the random
states a checkpoint needs for an exact resume."""

from mmlang.callbacks.report import StudyReport
from mmlang.callbacks.resume import ConfigInCheckpoint, RandomStateResume

__all__ = ["ConfigInCheckpoint", "RandomStateResume", "StudyReport"]
