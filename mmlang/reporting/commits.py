"""Which commits, machines and days a table's runs were made with, from each results.json's
``provenance``: ``commit`` (the git hash of the code that ran; null where it ran outside a git
checkout), ``dirty`` (whether that checkout had uncommitted changes; null where unknown),
``machine`` and ``date``. Runs recorded before results.json had a provenance are counted as
not recorded. Listed under the tables, and stamped under their figures (``Commits.stamp``)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from mmlang.provenance import commit_date, machine_label

NOT_RECORDED = "not recorded"
HEADING = "Commits the runs were made with (results.json provenance; dirty: with uncommitted changes):"


def _runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


@dataclass(frozen=True)
class Commits:
    """Runs per commit (None: a provenance without a commit), how many of them were dirty or
    of unknown state, runs per machine, the days they were recorded, and how many runs have no
    provenance at all."""

    runs: dict[str | None, int] = field(default_factory=dict)
    dirty: dict[str | None, int] = field(default_factory=dict)
    unknown: dict[str | None, int] = field(default_factory=dict)  # dirty: null
    not_recorded: int = 0
    machines: dict[str, int] = field(default_factory=dict)  # machine_label -> runs
    days: tuple[str, ...] = ()  # sorted YYYY-MM-DD

    @classmethod
    def of(cls, runs: Iterable[dict[str, Any]]) -> Commits:
        """Count the commits, machines and days of results.json payloads (or of anything with
        a ``provenance``). A run recorded without its day counts its commit's day: the run came
        on or after it."""
        commits, dirty, unknown, machines, days, missing = Counter(), Counter(), Counter(), Counter(), set(), 0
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
            if isinstance(provenance.get("machine"), dict):
                machines[machine_label(provenance["machine"])] += 1
            day = provenance.get("date") or (commit_date(commit) if commit else None)
            if day:
                days.add(day)
        return cls(dict(commits), dict(dirty), dict(unknown), missing, dict(machines), tuple(sorted(days)))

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

    def __add__(self, other: Commits) -> Commits:
        """The runs of both."""
        def summed(a: dict, b: dict) -> dict:
            return dict(Counter(a) + Counter(b))
        return Commits(summed(self.runs, other.runs), summed(self.dirty, other.dirty), summed(self.unknown, other.unknown),
                       self.not_recorded + other.not_recorded, summed(self.machines, other.machines),
                       tuple(sorted(set(self.days) | set(other.days))))

    def stamp(self) -> str:
        """One line for under a figure: the commits (short, most runs first), the machines and
        the days; empty without runs."""
        recorded = sum(self.runs.values())
        total = recorded + self.not_recorded
        if not total:
            return ""
        counted = total > 1
        parts = [f"measured {_runs(total)}" if counted else "measured"]
        if recorded:
            commits = sorted(self.runs, key=lambda c: (-self.runs[c], c or ""))
            parts[0] += " at " + ", ".join(self._short(c, counted) for c in commits)
            parts.append("; ".join(m + (f" ({n})" if counted else "")
                                   for m, n in sorted(self.machines.items(), key=lambda kv: -kv[1])) or "machine not recorded")
            parts.append(" to ".join(dict.fromkeys((self.days[0], self.days[-1]))) if self.days else "day not recorded")
        if self.not_recorded:
            parts.append(f"{self.not_recorded} without provenance" if recorded else "provenance not recorded")
        return " · ".join(parts)

    def _short(self, commit: str | None, counted: bool) -> str:
        """``0123456 (12, 1 dirty)`` with counts, ``0123456 (dirty)`` for one run."""
        name, dirty = commit[:7] if commit else "no git checkout", self.dirty.get(commit, 0)
        if counted:
            return f"{name} ({self.runs[commit]}" + (f", {dirty} dirty" if dirty else "") + ")"
        return name + (" (dirty)" if dirty else "")

    def markdown(self) -> str:
        """The heading and the list, for under a table; empty without runs."""
        lines = self.lines()
        return "\n".join([HEADING, "", *lines]) + "\n" if lines else ""
