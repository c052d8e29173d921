"""Which commits a table's runs were made with, from each results.json's ``provenance``:
``commit`` (the git hash of the code that ran; null where it ran outside a git checkout) and
``dirty`` (whether that checkout had uncommitted changes; null where unknown). Runs recorded
before results.json had a provenance are counted as not recorded."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

NOT_RECORDED = "not recorded"
HEADING = "Commits the runs were made with (results.json provenance; dirty: with uncommitted changes):"


def _runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


@dataclass(frozen=True)
class Commits:
    """Runs per commit (None: a provenance without a commit), how many of them were dirty or
    of unknown state, and how many runs have no provenance at all."""

    runs: dict[str | None, int] = field(default_factory=dict)
    dirty: dict[str | None, int] = field(default_factory=dict)
    unknown: dict[str | None, int] = field(default_factory=dict)  # dirty: null
    not_recorded: int = 0

    @classmethod
    def of(cls, runs: Iterable[dict[str, Any]]) -> Commits:
        """Count the commits of results.json payloads."""
        commits, dirty, unknown, missing = Counter(), Counter(), Counter(), 0
        for run in runs:
            provenance = run.get("provenance")
            if not isinstance(provenance, dict):
                missing += 1
                continue
            commit = provenance.get("commit")
            commit = None if commit is None else str(commit)
            commits[commit] += 1
            state = provenance.get("dirty")
            if state is None:
                unknown[commit] += 1
            elif state:
                dirty[commit] += 1
        return cls(dict(commits), dict(dirty), dict(unknown), missing)

    def lines(self) -> list[str]:
        """One Markdown list item per commit (most runs first), then runs without a commit and
        runs without a provenance: ``- `<hash>`: 12 runs (1 dirty)``, ``- not recorded: 90 runs``."""
        known = sorted((c for c in self.runs if c is not None), key=lambda c: (-self.runs[c], c))
        lines = []
        for commit in known:
            notes = [f"{self.dirty[commit]} dirty"] if self.dirty.get(commit) else []
            notes += [f"{self.unknown[commit]} with unknown dirty state"] if self.unknown.get(commit) else []
            lines.append(f"- `{commit}`: {_runs(self.runs[commit])}" + (f" ({', '.join(notes)})" if notes else ""))
        if None in self.runs:
            lines.append(f"- commit unknown (not run from a git checkout): {_runs(self.runs[None])}")
        if self.not_recorded:
            lines.append(f"- {NOT_RECORDED}: {_runs(self.not_recorded)}")
        return lines

    def markdown(self) -> str:
        """The heading and the list, for under a table; empty without runs."""
        lines = self.lines()
        return "\n".join([HEADING, "", *lines]) + "\n" if lines else ""
