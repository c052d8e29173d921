"""Analyses of finished runs side by side (mmlang/analysis/summary.py): what each state holds on
the generalization set against what the network says, and whether it predicts generalization.

    python tools/summarize_analyses.py experiments/analysis/small --out experiments/analysis/small_summary

Writes analysis_table.md, knows_vs_says.png and decodable_vs_generalization.png into --out.
"""

from __future__ import annotations

import argparse

from mmlang.analysis.summary import summarize


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("analyses", nargs="+", help="folders holding analysis.json files (searched recursively), or files")
    parser.add_argument("--out", required=True, help="folder for the table and figures")
    args = parser.parse_args()
    summary = summarize(args.analyses)
    written = summary.write(args.out)
    print(summary.markdown())
    print(f"{len(summary.runs)} analyses -> " + ", ".join(map(str, written)))


if __name__ == "__main__":
    main()
