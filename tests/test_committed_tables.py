"""Every number the project reports comes from committed results: each committed table is what
its registered command writes from the committed results.json files today, each generated
block of a document is what the committed results give, and the README's prose quotes no
measured number outside those blocks."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest

from mmlang.reporting import documents

ROOT = Path(__file__).resolve().parents[1]


def rebuild_tool() -> dict:
    return runpy.run_path(str(ROOT / "tools" / "rebuild_tables.py"))


@pytest.mark.long
def test_every_committed_table_is_what_its_command_writes_from_the_committed_results(tmp_path: Path) -> None:
    tool = rebuild_tool()
    tables = tool["registered"]()
    registered = {ROOT / t.out for t in tables}
    for folder in ("experiments/tables", "experiments/architectures/tables"):  # no table folder left out
        for table_folder in (p for p in (ROOT / folder).iterdir() if p.is_dir()):
            assert table_folder in registered, f"{table_folder.relative_to(ROOT)} is in no entry of experiments/tables.yaml"
    problems = tool["differences"](tables, tmp_path)
    assert not problems, "run `python tools/rebuild_tables.py` (and commit what it rewrites):\n" + "\n".join(problems)


@pytest.mark.long
def test_the_documents_generated_blocks_are_what_the_committed_results_give() -> None:
    assert not documents.stale_documents(), "run `python tools/rebuild_tables.py` (and commit what it rewrites)"


def test_a_stale_block_is_rewritten_and_an_unknown_one_refused(tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text("Intro.\n\n<!-- generated: default_job -->\n| typed | 99.9 |\n<!-- end generated -->\n\nEnd.\n")
    assert documents.stale_documents(tmp_path) == ["README.md"]
    assert documents.write_documents(tmp_path) == [readme]
    text = readme.read_text()
    assert "99.9" not in text and text.startswith("Intro.\n\n<!-- generated: default_job -->\n| runs | seeds |")
    assert text.endswith("<!-- end generated -->\n\nEnd.\n") and documents.stale_documents(tmp_path) == []
    with pytest.raises(ValueError, match="notes.md: generated block 'typed_numbers' has no writer; blocks: default_job, "):
        documents.filled("<!-- generated: typed_numbers -->\n1.0\n<!-- end generated -->\n", "notes.md")


def test_an_included_table_is_the_committed_file_or_one_of_its_tables() -> None:
    findings = ROOT / "experiments" / "tables" / "small" / "findings.md"
    name = str(findings.relative_to(ROOT))
    assert documents.include(name) == findings.read_text()
    first, second = documents.include(f"{name}#1"), documents.include(f"{name}#2")
    assert first.startswith("| finding | pairs |") and second.startswith("| finding | before |")
    assert findings.read_text().startswith(first) and second in findings.read_text()
    with pytest.raises(ValueError, match="has 2 tables; name one as #1 to #2"):
        documents.include(f"{name}#3")
    with pytest.raises(ValueError, match="not a committed Markdown file"):
        documents.include("experiments/tables/small/study_table.csv")


def test_a_quote_is_the_one_table_cell_it_names(tmp_path: Path) -> None:
    table = tmp_path / "table.md"
    table.write_text("| architecture | V1 | mean val |\n|---|---|---|\n| lstm | **80.5 ± 3.7** · p = 0.250 | 80.2 |\n"
                     "| lstm (lr 0.003) | 3.0 | 4.0 |\n\nA note.\n")
    text = ("The LSTM: <!--q table.md | lstm | V1 | p = ([0-9.]+) -->0.3<!--/q--> and "
            "<!--q table.md | lstm | mean val -->typed<!--/q--> on average.\n")
    assert documents.filled(text, "notes.md", tmp_path) == text.replace(">0.3<", ">0.250<").replace(">typed<", ">80.2<")
    assert documents.quote("table.md | lstm | V1", tmp_path) == "80.5 ± 3.7 · p = 0.250"  # bold marks dropped
    for ref, error in (("table.md | gru | V1", "0 rows of table.md with a 'V1' column hold \\['gru'\\]"),
                       ("table.md | lstm | V2", "0 rows"), ("missing.md | lstm | V1", "missing.md is not a committed file"),
                       ("table.md | lstm", "give `<file> | <row text> | <column>`"),
                       ("table.md | lstm | V1 | val ([0-9]+)", "does not match the cell")):
        with pytest.raises(ValueError, match=error):
            documents.quote(ref, tmp_path)


#: A measured number: a decimal, a percentage, a p-value.
MEASURED = re.compile(r"\d+\.\d+|\d+ ?%|p [=<>] ?0")


def prose(markdown: str) -> str:
    """``markdown`` without its generated blocks, code blocks, inline code and links' targets."""
    markdown = documents.BLOCK.sub("", markdown)
    markdown = re.sub(r"```.*?```", "", markdown, flags=re.S)
    markdown = re.sub(r"`[^`\n]*`", "", markdown)
    return re.sub(r"\]\([^)]*\)", "]", markdown)


def test_the_readme_quotes_measured_numbers_only_from_generated_blocks() -> None:
    found = [(n, line) for n, line in enumerate(prose((ROOT / "README.md").read_text()).splitlines(), 1)
             if MEASURED.search(line)]
    assert not found, ("README.md quotes measured numbers outside its generated blocks (put them in a block of "
                       "mmlang/reporting/documents.py, or link the table that holds them): "
                       + "; ".join(line.strip() for _, line in found))
    assert MEASURED.search(prose("Generalization was 84.0 ± 2.2 % here.\n"))  # the check can fail
    assert not MEASURED.search(prose("<!-- generated: findings -->\n84.0 %\n<!-- end generated -->\n"))


@pytest.mark.parametrize("name", documents.TRACED_DOCUMENTS)
def test_every_number_a_document_quotes_is_in_a_committed_source(name: str) -> None:
    untraced = documents.untraced_numbers(name)
    assert not untraced, (f"{name} quotes numbers that no generated block, quote or committed table linked "
                          f"from their section holds (line, number): {untraced}")


def test_a_number_is_traced_only_by_a_committed_table_its_section_links(tmp_path: Path) -> None:
    table = tmp_path / "experiments" / "tables" / "small"
    table.mkdir(parents=True)
    (table / "table.md").write_text("| condition | gen |\n|---|---|\n| V1 | 84.0 ± 2.2 |\n")
    (tmp_path / "experiments" / "tables.yaml").write_text("- out: experiments/tables/small\n  command: tools/make_table.py\n")
    (tmp_path / "notes.md").write_text("84.0 is in the table\n")
    (tmp_path / "doc.md").write_text(
        "# Doc\n\nV1 gives 84.0 ± 2.2 % ([table](experiments/tables/small/table.md)).\n\n"
        "## Elsewhere\n\nV1 gives 84.0 % and 91.5 % here ([notes](notes.md)).\n\n"
        "## Quoted\n\n<!--q experiments/tables/small/table.md | V1 | gen -->84.0 ± 2.2<!--/q--> and `0.25`\n")
    assert documents.untraced_numbers("doc.md", tmp_path) == [(7, "84.0"), (7, "91.5")]


def test_a_benchmark_block_names_a_table_and_records_that_exist() -> None:
    from mmlang.reporting.benchmarks import TABLES, benchmark_table

    assert "| pinned (default) | AVX2 |" in benchmark_table("kernels:kernels")
    with pytest.raises(ValueError, match="tables: " + ", ".join(TABLES) + "$"):
        benchmark_table("speed:kernels")
    with pytest.raises(ValueError, match="no record nowhere.json .*--record docs/benchmarks/<record>.json"):
        benchmark_table("generation:nowhere")


def test_every_document_is_traced() -> None:
    pages = {"README.md", *(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md")),
             *(str(p.relative_to(ROOT)) for p in (ROOT / "experiments").rglob("README.md"))}
    assert pages == set(documents.TRACED_DOCUMENTS), "list the new document in documents.TRACED_DOCUMENTS"
