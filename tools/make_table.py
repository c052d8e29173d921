"""The study's results table from finished grid runs: mean (std) over seeds per condition.

    python tools/make_table.py experiments/results/small --out experiments/tables/small
    python tools/make_table.py outputs/grid/study --out outputs/tables/study

Reads every results.json under the given folders, prints the Markdown table and writes
study_table.{md,csv,tex}, generalization_joints.png (with vs without joints) and
generalization_interactions.png (per held-out interaction) into --out. Runs of different
grids (scale, model, schedule) or the same seed twice are refused.
"""

from __future__ import annotations

import argparse

from mmlang.metrics.study_table import build_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="folders holding the runs' results.json (searched recursively), or files")
    parser.add_argument("--metric", default="sentence_acc", help="metric key, e.g. sentence_acc, slot_acc/object")
    parser.add_argument("--out", default="outputs/study_table", help="folder for the tables and figures")
    args = parser.parse_args()
    table = build_table(args.runs, args.metric)
    written = table.write(args.out)
    print(table.markdown())
    print(f"{sum(len(c.seeds) for c in table.cells.values())} runs -> " + ", ".join(map(str, written)))


if __name__ == "__main__":
    main()
