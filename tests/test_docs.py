"""The benchmark tables docs/performance.md quotes are the ones tools/benchmark.py writes from
its committed records (docs/benchmarks/*.json): a figure cannot drift from its measurement."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "docs" / "benchmarks"


def benchmark_tool() -> ModuleType:
    spec = importlib.util.spec_from_file_location("benchmark_tool", ROOT / "tools" / "benchmark.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def record(name: str) -> dict:
    return json.loads((RECORDS / f"{name}.json").read_text())


@pytest.mark.parametrize("table, records", [("kernels_table", ["kernels"]),
                                            ("backbone_table", ["backbone_pinned", "backbone_native"])])
def test_performance_tables_are_written_from_their_committed_records(table: str, records: list[str]) -> None:
    expected = getattr(benchmark_tool(), table)(*(record(name) for name in records))
    text = (ROOT / "docs" / "performance.md").read_text()
    assert expected in text, f"docs/performance.md does not hold {table}'s table of {records}:\n{expected}"
