"""The numbers the documents quote, written from committed results rather than typed.

A Markdown file holds a generated block as

    <!-- generated: <name> -->
    ...
    <!-- end generated -->

and ``BLOCKS[<name>]`` writes what goes between the two lines, from the committed results.json
files through the same reports as the tables (the writers: ``mmlang.reporting.blocks``; a
committed table file: ``include``; a benchmark record's table: ``benchmark``). A number in a sentence is a quote of a committed
table's cell,

    <!--q experiments/tables/small/findings.md | V1 C6 O4 A4; V1 C6 O9-notX A4 | Welch -->p = 0.003<!--/q-->

(the file, text that picks one row, the column's header, and optionally a regular expression
whose first group is the part of the cell quoted); the reader sees the value only.
``tools/rebuild_tables.py`` rewrites every block and quote of ``DOCUMENTS`` (``--check`` lists
the stale ones; tests/test_committed_tables.py fails on any), and the committed tables are
themselves rebuilt from the committed runs by that test, so a quoted number cannot drift from
the runs it summarizes.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

from omegaconf import OmegaConf

from mmlang.files import PROJECT_ROOT
from mmlang.reporting.benchmarks import RECORDS_DIR, benchmark_table
from mmlang.reporting.blocks import WRITERS
#: The documents that hold generated blocks or quotes (relative to the project root).
DOCUMENTS = ("README.md", "experiments/README.md", "experiments/architectures/README.md",
             "experiments/analysis/README.md", "experiments/reruns/README.md", "docs/performance.md",
             "docs/grid.md")
#: The documents whose every measured number is traced to a committed source (``untraced_numbers``).
TRACED_DOCUMENTS = ("README.md", "docs/performance.md", "experiments/README.md", "experiments/architectures/README.md", "experiments/analysis/README.md",
                    "experiments/choices/README.md", "experiments/reruns/README.md",
                    "experiments/main_job/README.md", "docs/design.md", "docs/grid.md",
                    "docs/analysis.md", "docs/extending.md")
BLOCK = re.compile(r"(<!-- generated: (?P<name>[a-z_]+)(?: (?P<arg>\S+))? -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)
QUOTE = re.compile(r"(<!--q (?P<ref>[^>]*?) -->)(?P<value>[^<]*)(<!--/q-->)")

def include(path: str) -> str:
    """A committed table file's contents (``<!-- generated: include <path> -->``), or its k-th
    table alone (``<path>#<k>``, from 1): a table shown in a document is the file, not a copy."""
    name, _, part = path.partition("#")
    file = PROJECT_ROOT / name
    if not file.is_file() or file.suffix != ".md":
        raise ValueError(f"include {path!r}: not a committed Markdown file under {PROJECT_ROOT}")
    text = file.read_text()
    if not part:
        return text
    tables = re.findall(r"(?:^\|.*\n)+", text, flags=re.M)
    if not part.isdigit() or not 1 <= int(part) <= len(tables):
        raise ValueError(f"include {path!r}: {name} has {len(tables)} tables; name one as #1 to #{len(tables)}")
    return tables[int(part) - 1]


#: The block writers: ``name`` (no argument) or ``name <argument>``.
BLOCKS: dict[str, Callable[..., str]] = {**WRITERS, "include": include, "benchmark": benchmark_table}


def _markdown_rows(path: Path) -> list[tuple[list[str], list[str]]]:
    """Every row of every Markdown table in ``path``, as ``(headers, cells)``."""
    rows, header = [], None
    for line in path.read_text().splitlines():
        if not line.startswith("|"):
            header = None
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = cells
        elif not all(set(c) <= set("-: ") for c in cells):
            rows.append((header, cells))
    return rows


def quote(ref: str, root: Path = PROJECT_ROOT) -> str:
    """The value a quote's reference names: ``<file> | <row text>[; <more row text>] | <column>
    [| <regex>]``: the one row of the file's tables that has every row text as one of its cells and
    has the column (the first of that header), that cell (bold marks dropped), or the regex's
    first group in it (a regex cannot hold ``|``)."""
    parts = [p.strip() for p in ref.split("|")]
    if len(parts) not in (3, 4):
        raise ValueError(f"quote {ref!r}: give `<file> | <row text> | <column>` and optionally `| <regex>`")
    file, row_text, column = parts[:3]
    path = root / file
    if not path.is_file():
        raise ValueError(f"quote {ref!r}: {file} is not a committed file")
    needles = [n.strip() for n in row_text.split(";")]
    rows = [(h, c) for h, c in _markdown_rows(path)
            if column in h and all(n in (cell.replace("**", "") for cell in c) for n in needles)]
    if len(rows) != 1:
        raise ValueError(f"quote {ref!r}: {len(rows)} rows of {file} with a {column!r} column hold {needles}; "
                         "name text that picks exactly one")
    header, cells = rows[0]
    cell = cells[header.index(column)].replace("**", "")
    if len(parts) == 4:
        found = re.search(parts[3], cell)
        if not found:
            raise ValueError(f"quote {ref!r}: {parts[3]!r} does not match the cell {cell!r}")
        cell = found.group(1)
    return cell


def filled(text: str, where: str = "document", root: Path = PROJECT_ROOT) -> str:
    """``text`` with every generated block and quote rewritten; refuses a block no function
    writes and a quote that does not name one cell."""
    def body(match: re.Match) -> str:
        name = match["name"]
        if name not in BLOCKS:
            raise ValueError(f"{where}: generated block {name!r} has no writer; blocks: {', '.join(BLOCKS)}")
        try:
            return match[1] + (BLOCKS[name](match["arg"]) if match["arg"] else BLOCKS[name]()) + match[5]
        except (TypeError, ValueError) as error:
            raise ValueError(f"{where}: generated block {name!r}: {error}") from None

    def value(match: re.Match) -> str:
        try:
            return match[1] + quote(match["ref"], root) + match[4]
        except ValueError as error:
            raise ValueError(f"{where}: {error}") from None
    return QUOTE.sub(value, BLOCK.sub(body, text))


#: A measured number in prose: a decimal, or a whole percentage.
MEASURED = re.compile(r"(?<![\w.])\d+\.\d+|(?<![\w.])\d+(?= ?%)")


def committed_tables(root: Path = PROJECT_ROOT) -> list[Path]:
    """The folders whose files are rebuilt from committed runs: every ``out`` of
    experiments/tables.yaml, and the benchmark records."""
    entries = OmegaConf.to_container(OmegaConf.load(root / "experiments" / "tables.yaml")) or []
    return [(root / out).resolve() for out in {e["out"] for e in entries} | {RECORDS_DIR}]


def _numbers(text: str) -> set[str]:
    return set(re.findall(r"\d+(?:\.\d+)?", text))


def _prose(text: str) -> str:
    """``text`` with its quotes, code and links' targets blanked (lines kept)."""
    def blank(match: re.Match) -> str:
        return re.sub(r"[^\n]", " ", match[0])
    for pattern in (QUOTE, re.compile(r"```.*?```", re.S), re.compile(r"`[^`\n]*`"), re.compile(r"\]\([^)]*\)")):
        text = pattern.sub(blank, text)
    return text


def untraced_numbers(name: str, root: Path = PROJECT_ROOT) -> list[tuple[int, str]]:
    """The measured numbers of document ``name``'s prose that no committed source holds, as
    ``(line, number)``. A number is traced when it is in a generated block or a quote, or when a
    committed table that its ``##`` section links (a file, or a folder's files, under
    ``committed_tables``) holds it: every such table is rebuilt from the runs by
    tests/test_committed_tables.py, so a sentence cannot quote what no run gave."""
    path = root / name
    text = BLOCK.sub(lambda m: re.sub(r"[^\n]", " ", m[0]), path.read_text())
    tables = committed_tables(root)
    untraced, line = [], 1
    for section in re.split(r"(?m)^(?=##? )", text):
        held: set[str] = set()
        for target in re.findall(r"\]\(([^)#\s]+)", section):
            linked = (path.parent / target).resolve()
            if not any(linked == t or t in linked.parents or linked in t.parents for t in tables):
                continue
            files = [linked] if linked.is_file() else sorted(linked.rglob("*")) if linked.is_dir() else []
            for file in files:
                if file.suffix in (".md", ".json", ".csv") and any(t == file.parent or t in file.parents for t in tables):
                    held |= _numbers(file.read_text())
        for n, row in enumerate(_prose(section).splitlines(), line):
            untraced += [(n, number) for number in MEASURED.findall(row) if number not in held]
        line += section.count("\n")
    return untraced


def stale_documents(root: Path = PROJECT_ROOT) -> list[str]:
    """The documents whose generated blocks differ from what the committed results give now."""
    return [name for name in DOCUMENTS if (root / name).is_file()
            and filled((root / name).read_text(), name, root) != (root / name).read_text()]


def write_documents(root: Path = PROJECT_ROOT) -> list[Path]:
    """Rewrite every generated block of ``DOCUMENTS``; returns the files that changed."""
    changed = []
    for name in DOCUMENTS:
        path = root / name
        if not path.is_file():
            continue
        text = path.read_text()
        new = filled(text, name, root)
        if new != text:
            path.write_text(new)
            changed.append(path)
    return changed
