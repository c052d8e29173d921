"""Lightning callbacks of the study: the final report over every evaluated set."""

from mmlang.callbacks.report import StudyReport

__all__ = ["StudyReport"]
