"""Rebuild every committed table from the committed results, with the commands that
experiments/tables.yaml lists (one per table folder; each is a tools/ report run from the
project root), and the generated blocks of the documents (mmlang.reporting.documents):

    python tools/rebuild_tables.py            # rewrite every committed table, figure and block in place
    python tools/rebuild_tables.py --check    # rebuild into a scratch folder and list what differs
    python tools/rebuild_tables.py --untraced experiments/README.md   # its numbers no committed table holds

--check compares the text files (Markdown, CSV, LaTeX: every number a table holds) byte for
byte, lists a committed text file that no command writes and every document whose generated
blocks are stale, and exits with status 1 if anything differs; figures are redrawn by the first
form only (their pixels depend on the fonts). tests/test_committed_tables.py runs the check.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import runpy
import shlex
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from omegaconf import OmegaConf

from mmlang.reporting.documents import TRACED_DOCUMENTS, stale_documents, untraced_numbers, write_documents

ROOT = Path(__file__).resolve().parents[1]
REGISTRY = ROOT / "experiments" / "tables.yaml"
#: The files whose bytes are a table's numbers.
TEXT_SUFFIXES = (".md", ".csv", ".tex")


@dataclass(frozen=True)
class Table:
    """One registered command and the folder it writes (relative to the project root)."""

    out: str
    command: str

    def run(self, out: Path) -> list[Path]:
        """Run the command with ``--out out`` (in this process, as ``python <tool> ...`` would,
        its printout kept back); the text files it wrote there."""
        argv = shlex.split(self.command)
        tool = ROOT / argv[0]
        if not tool.is_file():
            raise FileNotFoundError(f"{REGISTRY.name}: {argv[0]!r} is not a file under {ROOT}")
        saved, sys.argv = sys.argv, [str(tool), *argv[1:], "--out", str(out)]
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                runpy.run_path(str(tool), run_name="__main__")
        except SystemExit as error:
            raise RuntimeError(f"`{self.command}` refused its arguments (exit {error.code})") from None
        finally:
            sys.argv = saved
        return sorted(p for p in out.iterdir() if p.suffix in TEXT_SUFFIXES)


def registered(path: Path = REGISTRY) -> list[Table]:
    """The tables experiments/tables.yaml lists, checked for what each entry needs."""
    entries = OmegaConf.to_container(OmegaConf.load(path)) or []
    tables = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict) or set(entry) != {"out", "command"}:
            raise ValueError(f"{path}: entry {i} is {entry!r}; each entry has exactly `out` and `command`")
        tables.append(Table(str(entry["out"]), str(entry["command"])))
    return tables


def differences(tables: list[Table], scratch: Path) -> list[str]:
    """What differs between the committed tables and the same commands run into ``scratch``."""
    problems, written = [], set()
    for i, table in enumerate(tables):
        out = scratch / str(i)
        out.mkdir(parents=True)
        for new in table.run(out):
            committed = ROOT / table.out / new.name
            written.add(committed)
            if not committed.is_file():
                problems.append(f"{table.out}/{new.name}: written by `{table.command}` but not committed")
            elif committed.read_bytes() != new.read_bytes():
                problems.append(f"{table.out}/{new.name}: differs from what `{table.command}` writes now")
    for folder in sorted({ROOT / t.out for t in tables}):
        for stale in sorted(p for p in folder.iterdir() if p.suffix in TEXT_SUFFIXES and p not in written):
            problems.append(f"{stale.relative_to(ROOT)}: committed, but no command of {REGISTRY.name} writes it")
    return problems


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only list what differs (exit status 1 if anything)")
    parser.add_argument("--untraced", nargs="+", metavar="DOCUMENT",
                        help="list the measured numbers of these documents (paths from the project root) that no "
                             "generated block, quote or committed table linked from their section holds")
    args = parser.parse_args()
    if args.untraced:
        found = [(name, *hit) for name in args.untraced for hit in untraced_numbers(name)]
        for name, line, number in found:
            print(f"{name}:{line}: {number}")
        print(f"{len(found)} untraced numbers in {len(args.untraced)} documents")
        sys.exit(1 if found else 0)
    tables = registered()
    if args.check:
        with tempfile.TemporaryDirectory(prefix="mmlang_tables_") as scratch:
            problems = differences(tables, Path(scratch))
        problems += [f"{name}: its generated blocks differ from what the committed results give now"
                     for name in stale_documents()]
        problems += [f"{name}:{line}: {number} is in no generated block, quote or linked committed table"
                     for name in TRACED_DOCUMENTS for line, number in untraced_numbers(name)]
        print("\n".join(problems) or f"all {len(tables)} table commands reproduce the committed tables")
        sys.exit(1 if problems else 0)
    for table in tables:
        print(f"{table.out} <- {table.command}")
        table.run(ROOT / table.out)
    for path in write_documents():
        print(f"{path.relative_to(ROOT)}: generated blocks rewritten")


if __name__ == "__main__":
    main()
