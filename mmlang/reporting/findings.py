"""The study's findings judged on the grid's table, pair by pair: each finding changes one knob
(more object classes, colour overlap, a distractor, the joints) and claims a direction for
generalization; every pair of conditions that differ only in that knob is tested.

The rule: Welch's two-sided t-test over the seeds' generalization accuracies (each condition on
its own visibility's generalization set). A pair agrees with the study when p < 0.05 and the
difference has the study's sign, contradicts it when p < 0.05 with the other sign, and is
undecided otherwise: with three seeds a side only large, consistent differences reach p < 0.05,
so "undecided" says that the seeds cannot tell, not that the conditions are equal.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

from mmlang.data.conditions import ConditionName
from mmlang.reporting.repeats import SIGNIFICANCE, Spread, p_text, welch
from mmlang.reporting.study_table import GENERALIZATION, StudyTable, cell_label, study_order

FINDINGS_FILE = "findings.md"
AGREES, CONTRADICTS, UNDECIDED = "as the study", "opposite", "undecided"


@dataclass(frozen=True)
class Finding:
    """A claim of the study: changing one knob from ``before`` to ``after`` raises generalization."""

    title: str
    knob: str  # a ConditionName field, or "joints"
    before: str
    after: str

    def after_of(self, condition: str, joints: bool) -> tuple[str, bool] | None:
        """The pair partner of ``(condition, joints)`` on the ``before`` side, or None."""
        if self.knob == "joints":
            return None if joints else (condition, True)
        name = ConditionName.parse(condition)
        if getattr(name, self.knob) != self.before:
            return None
        try:
            return replace(name, **{self.knob: self.after}).name, joints
        except ValueError:
            return None


#: The study's findings 2 to 5 as knob changes towards higher generalization (finding 1 is a
#: level, C1-O4 near 0 %, not a pair); a distractor lowers it, so V2 -> V1 raises it.
FINDINGS: tuple[Finding, ...] = (
    Finding("2. more object classes raise generalization (O4 -> O9-notX)", "objects", "o4", "o9_notx"),
    Finding("2. more object classes raise generalization (O4 -> O9-X)", "objects", "o4", "o9_x"),
    Finding("3. colour overlap raises it (C1 -> C6)", "colours", "c1", "c6"),
    Finding("3. colour overlap raises it (O9-X -> O9-notX)", "objects", "o9_x", "o9_notx"),
    Finding("4. a distractor lowers it (V2 -> V1)", "visibility", "v2", "v1"),
    Finding("5. the joints raise it (without -> with joints)", "joints", "without", "with"),
)


@dataclass(frozen=True)
class Pair:
    finding: Finding
    before: tuple[str, bool]
    after: tuple[str, bool]
    before_spread: Spread
    after_spread: Spread
    test: tuple[float, float] | None  # (after - before, p)

    @property
    def verdict(self) -> str:
        return verdict_of(self.test)


def verdict_of(test: tuple[float, float] | None) -> str:
    """A test's ``(after - before, p)`` read against the study's claim that after is higher."""
    if test is None or test[1] >= SIGNIFICANCE:
        return UNDECIDED
    return AGREES if test[0] > 0 else CONTRADICTS


def judge(table: StudyTable, findings: tuple[Finding, ...] = FINDINGS) -> list[Pair]:
    """Every testable pair of ``table`` for each finding, in the table's condition order."""
    pairs = []
    for finding in findings:
        for before in sorted(table.cells, key=study_order):
            after = finding.after_of(*before)
            if after is None or after not in table.cells:
                continue
            spreads = [table.spread(c, j, GENERALIZATION) for c, j in (before, after)]
            if None in spreads:
                continue
            pairs.append(Pair(finding, before, after, spreads[0], spreads[1], welch(spreads[1], spreads[0])))
    return pairs


def markdown(pairs: list[Pair]) -> str:
    """A summary per finding (pairs as the study / opposite / undecided), then every pair."""
    lines = ["| finding | pairs | as the study | opposite | undecided |", "|---|---|---|---|---|"]
    for finding in dict.fromkeys(p.finding for p in pairs):
        counts = Counter(p.verdict for p in pairs if p.finding == finding)
        lines.append(f"| {finding.title} | {sum(counts.values())} | {counts[AGREES]} | {counts[CONTRADICTS]} | "
                     f"{counts[UNDECIDED]} |")
    lines += ["", "| finding | before | after | generalization before | after | Δ points | Welch | verdict |",
              "|---|---|---|---|---|---|---|---|"]
    for p in pairs:
        diff, pvalue = ("n/a", "n/a") if p.test is None else (f"{100 * p.test[0]:+.1f}", p_text(p.test[1]))
        lines.append(f"| {p.finding.title.split(' ', 1)[0]} | {cell_label(*p.before)} | {cell_label(*p.after)} | "
                     f"{p.before_spread.percent()} (n={p.before_spread.n}) | {p.after_spread.percent()} "
                     f"(n={p.after_spread.n}) | {diff} | {pvalue} | {p.verdict} |")
    lines += ["", f"Generalization: free-running sentence accuracy on the condition's own generalization set "
                  f"(V1 or V2), mean ± std over seeds (n). Verdict: Welch's two-sided t-test over seeds, "
                  f"p < {SIGNIFICANCE} with the study's sign ({AGREES}) or the other ({CONTRADICTS}); "
                  f"otherwise {UNDECIDED}: the seeds cannot tell. Pairs differ in one knob only. {len(pairs)} "
                  f"pairs are tested: were no knob to matter, about {SIGNIFICANCE * len(pairs):.1f} would reach "
                  f"p < {SIGNIFICANCE} by chance."]
    return "\n".join(lines) + "\n"


def write(table: StudyTable, out_dir: str | Path) -> Path:
    """``findings.md`` of ``table`` into ``out_dir``."""
    path = Path(out_dir) / FINDINGS_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(markdown(judge(table)))
    return path
