"""Lightning callbacks of the study: the final report over every evaluated set, and what a
checkpoint needs for an exact resume (random states, the schedule after its epoch's step)."""

from mmlang.callbacks.report import StudyReport
from mmlang.callbacks.resume import AtomicCheckpointIO, ConfigInCheckpoint, EpochEndSchedule, RandomStateResume

__all__ = ["AtomicCheckpointIO", "ConfigInCheckpoint", "EpochEndSchedule", "RandomStateResume", "StudyReport"]
