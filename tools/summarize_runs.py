"""Mean and standard deviation over repeated runs of one experiment, as the study reports them.

    python train.py -m seed=0,1,2     # three repeats, in outputs/default/multirun_<time>/{0,1,2}
    python tools/summarize_runs.py outputs/default/multirun_<time>/*/ --out outputs/summary

Prints a markdown table (sentence accuracy, mean ± std in percent, one column per set) and
writes summary.json and summary.png (stamped with the runs' commits, machines and days) into --out. Runs whose configs differ in anything but the
seed and their output paths are refused.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from mmlang.provenance import Commits
from mmlang.records import load_runs
from mmlang.reporting.repeats import markdown_table, plot_summary, summarize
from mmlang.visualize import stamp_figure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="run directories (each with a results.json)")
    parser.add_argument("--metric", default="sentence_acc", help="metric key, e.g. sentence_acc, frame_acc, slot_acc/object")
    parser.add_argument("--out", default="outputs/summary", help="folder for summary.json and summary.png")
    args = parser.parse_args()
    runs = load_runs(args.runs)
    summary = summarize(runs, args.metric)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plain = {s: {m: dataclasses.asdict(v) for m, v in modes.items()} for s, modes in summary.items()}
    (out / "summary.json").write_text(json.dumps({"metric": args.metric, "runs": args.runs, "summary": plain}, indent=2))
    png = stamp_figure(plot_summary(summary, out / "summary.png", args.metric), Commits.of(runs).stamp())
    print(markdown_table(summary))
    print(f"\n{len(args.runs)} runs -> {out / 'summary.json'}, {png}")


if __name__ == "__main__":
    main()
