"""The study's results table from finished grid runs: mean (std) over seeds per condition.

    python tools/make_table.py experiments/results/small --out experiments/tables/small
    python tools/make_table.py outputs/grid/study --out outputs/tables/study

Reads every results.json under the given folders, prints the Markdown table and writes
study_table.{md,csv,tex}, generalization_joints.png (with vs without joints) and
generalization_interactions.png (per held-out interaction) into --out, and findings.md: the
study's findings judged pair by pair with Welch tests (mmlang.reporting.findings). Runs of different
grids (scale, model, schedule) or the same seed twice are refused. Under the Markdown table (of
either kind): the commits the runs were made with (results.json's provenance), runs per commit,
dirty ones counted, and "not recorded: N runs" for results.json without a provenance.

The architecture comparison (rows architectures, columns its six conditions, Welch tests
against the study's LSTM, whose runs are the grid's):

    python tools/make_table.py experiments/results/small \
        --architectures experiments/architectures/results/small --out experiments/architectures/tables/small \
        --tuning experiments/architectures/tuning/small

--tuning adds the tuning trials' table and figure (mmlang.reporting.tuning: the learning rate each
architecture keeps, chosen on validation only).

The learning curve (mmlang.reporting.learning_curve: validation and generalization against the
training episodes, each size tested against the whole split), from grid=learning_curve's runs and
grid=large's:

    python tools/make_table.py experiments/results/large_learning_curve experiments/results/large \
        --learning-curve --out experiments/tables/large

The tuning redone by generalization on the dev leave-outs only (mmlang.reporting.tuning; a run on
a test leave-out among RUNS is refused), from comparison=dev_tuning's runs:

    python tools/make_table.py experiments/architectures/dev_tuning/small --dev-tuning \
        --out experiments/architectures/tables/small

The routing search (mmlang.reporting.routing: which modalities each word slot reads, selected by
each slot's generalization on the dev leave-outs only), from comparison=dev_routing's runs:

    python tools/make_table.py experiments/architectures/dev_routing/small --dev-routing \
        --out experiments/architectures/tables/small

The comparison on the test leave-outs (mmlang.reporting.architecture_leave_outs: each architecture's
generalization over them, a paired test against the LSTM, the ranking on each and its Kendall's W),
from every run of the comparison and its baseline (dev leave-outs are passed over):

    python tools/make_table.py experiments/results/small experiments/results/small_leave_outs \
        experiments/architectures/results/small experiments/architectures/leave_outs/small \
        --across-leave-outs --out experiments/architectures/tables/small_leave_outs

Two scales side by side (mmlang.reporting.scales: per condition train, val, generalization and the
fit gap at each scale, tested between them, and the findings judged at both), from grid=large's
runs beside the small grid's; also writes the large scale's own study table and findings:

    python tools/make_table.py experiments/results/large --beside experiments/results/small \
        --out experiments/tables/large

The grid on other leave-outs (mmlang.reporting.leave_outs: generalization per leave-out, the spread
a leave-out causes beside the seeds', and each finding pair tested over the leave-outs), from
grid=leave_outs's runs beside grid=small's (the study's leave-out), with --draws the data-seed
study's spreads beside them:

    python tools/make_table.py experiments/results/small --leave-outs experiments/results/small_leave_outs \
        --draws experiments/results/small_data_seeds --out experiments/tables/small_leave_outs

A grid made again (grid=small_rerun, mmlang.reporting.replication: per condition both runs' validation
and generalization with Welch tests, each finding pair's verdict in both), its runs as RUNS (the
study table and findings of the rerun are written too) beside the committed runs they repeat:

    python tools/make_table.py experiments/reruns/small_grid --replicates experiments/results/small \
        --out experiments/tables/small_rerun

Where a test accuracy's spread comes from (mmlang.reporting.variance: test draw, training seed,
data seed), from grid=data_seeds's runs:

    python tools/make_table.py experiments/results/small_data_seeds --variance --out experiments/tables/small_data_seeds
"""

from __future__ import annotations

import argparse

from mmlang.reporting.architecture_leave_outs import build_architectures_across_leave_outs
from mmlang.reporting.architecture_table import build_architecture_table
from mmlang.reporting import findings
from mmlang.reporting.learning_curve import build_learning_curve
from mmlang.reporting.leave_outs import build_leave_out_study
from mmlang.reporting.replication import build_replication
from mmlang.reporting.routing import build_dev_routing_table
from mmlang.reporting.scales import build_scale_comparison
from mmlang.reporting.study_table import build_table
from mmlang.reporting.tuning import build_dev_tuning_table, build_tuning_table
from mmlang.reporting.variance import build_variance_study


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="folders holding the runs' results.json (searched recursively), or files")
    parser.add_argument("--metric", default="sentence_acc", help="metric key, e.g. sentence_acc, slot_acc/object")
    parser.add_argument("--out", default="outputs/study_table", help="folder for the tables and figures")
    parser.add_argument("--architectures", nargs="+", metavar="FOLDER",
                        help="the comparison's runs: build the architecture table, with RUNS as the baseline's")
    parser.add_argument("--tuning", nargs="+", metavar="FOLDER",
                        help="with --architectures: the tuning trials' runs (conf/comparison/tuning.yaml)")
    parser.add_argument("--beside", nargs="+", metavar="FOLDER",
                        help="a smaller scale's runs of the same conditions: add the two scales side by side")
    parser.add_argument("--replicates", nargs="+", metavar="FOLDER",
                        help="the committed runs RUNS repeat with the same config: add the replication beside them")
    parser.add_argument("--leave-outs", nargs="+", metavar="FOLDER",
                        help="grid=leave_outs's runs: the grid judged across leave-outs, RUNS being the study's")
    parser.add_argument("--draws", nargs="+", metavar="FOLDER",
                        help="with --leave-outs: grid=data_seeds's runs, whose data-seed and test-draw spreads are shown")
    report = parser.add_mutually_exclusive_group()
    report.add_argument("--learning-curve", action="store_true",
                        help="RUNS are a learning curve's (grid=learning_curve's and grid=large's): tabulate and plot it")
    report.add_argument("--across-leave-outs", action="store_true",
                        help="RUNS are the comparison's and its baseline's on test leave-outs: rank them on each")
    report.add_argument("--dev-tuning", action="store_true",
                        help="RUNS are comparison=dev_tuning's: the rate each architecture keeps by dev generalization")
    report.add_argument("--dev-routing", action="store_true",
                        help="RUNS are comparison=dev_routing's: the route each word slot keeps by dev generalization")
    report.add_argument("--variance", action="store_true",
                        help="RUNS are grid=data_seeds's: split each test accuracy's spread into its sources")
    args = parser.parse_args()
    if (args.learning_curve or args.variance) and args.architectures:
        parser.error("--learning-curve and --variance read RUNS alone; --architectures is another report")
    if args.beside and (args.learning_curve or args.variance or args.architectures):
        parser.error("--beside compares two study tables; --learning-curve, --variance and --architectures are other reports")
    if args.beside and args.metric != "sentence_acc":
        parser.error(f"--beside compares sentence accuracy (its findings are claims about it), not --metric {args.metric}")
    if args.replicates and (args.beside or args.learning_curve or args.variance or args.architectures or args.leave_outs
                            or args.dev_tuning or args.dev_routing or args.across_leave_outs or args.metric != "sentence_acc"):
        parser.error("--replicates compares two study tables by sentence accuracy; drop the other report options")
    if args.tuning and not args.architectures:
        parser.error("--tuning needs --architectures: a trial is judged beside its architecture's default run")
    if args.draws and not args.leave_outs:
        parser.error("--draws needs --leave-outs: its spreads are shown beside the leave-outs'")
    if args.leave_outs:
        if args.learning_curve or args.variance or args.architectures or args.beside or args.metric != "sentence_acc":
            parser.error("--leave-outs is its own report of sentence accuracy; drop the other report options")
        study = build_leave_out_study(args.runs, args.leave_outs, build_variance_study(args.draws) if args.draws else None)
        print(study.markdown())
        print(" -> " + ", ".join(map(str, study.write(args.out))))
        return
    if args.dev_tuning or args.dev_routing or args.across_leave_outs:
        if args.architectures or args.beside or args.metric != "sentence_acc":
            parser.error("--dev-tuning, --dev-routing and --across-leave-outs read RUNS alone, by sentence accuracy")
        build = (build_dev_tuning_table if args.dev_tuning else build_dev_routing_table if args.dev_routing
                 else build_architectures_across_leave_outs)
        report = build(args.runs)
        print(report.markdown())
        print(" -> " + ", ".join(map(str, report.write(args.out))))
        return
    if args.learning_curve or args.variance:
        report = build_learning_curve(args.runs) if args.learning_curve else build_variance_study(args.runs)
        written = report.write(args.out)
        print(report.markdown())
        print(" -> " + ", ".join(map(str, written)))
        return
    if args.architectures:
        if args.tuning:
            tuning = build_tuning_table(args.tuning, [*args.architectures, *args.runs])
            print(tuning.markdown())
            print("tuning -> " + ", ".join(map(str, tuning.write(args.out))))
        comparison = build_architecture_table(args.architectures, args.runs)
        written = comparison.write(args.out)
        print(comparison.markdown())
        print(f"{len(comparison.cells)} cells -> " + ", ".join(map(str, written)))
        return
    table = build_table(args.runs, args.metric)
    if args.beside:
        scales = build_scale_comparison(args.beside, table)
        print(scales.markdown())
        print("scales -> " + ", ".join(map(str, scales.write(args.out))))
    if args.replicates:
        replication = build_replication(args.replicates, args.runs)
        print(replication.markdown())
        print("replication -> " + ", ".join(map(str, replication.write(args.out))))
    written = table.write(args.out)
    if args.metric == "sentence_acc":  # the findings are claims about sentence accuracy
        written.append(findings.write(table, args.out))
    print(table.markdown())
    print(f"{sum(len(c.seeds) for c in table.cells.values())} runs -> " + ", ".join(map(str, written)))


if __name__ == "__main__":
    main()
