"""The routing search (comparison=dev_routing): each word slot keeps the route under which its own
word generalizes best on the dev leave-outs, a test leave-out's run stops it, and the selected
architecture's YAML holds what the committed search selects."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers import ROOT, composed, fabricate_run, run_cli, swept_jobs
from omegaconf import OmegaConf

from mmlang.data.conditions import DEV_TUNING_CONDITIONS
from mmlang.data.leave_outs import DEV_GRID_LEAVE_OUTS, ProtocolError
from mmlang.reporting.routing import SENTENCE, build_dev_routing_table

#: The committed search and the architecture it selects.
COMMITTED = ROOT / "experiments" / "architectures" / "dev_routing" / "small"
SELECTED = "arch=slots_selected_attention"


def fabricate_candidate(root: Path, route: str, experiment: str, leave_out: str, slots: dict[str, float]) -> Path:
    """A candidate's run with the given word accuracies on its generalization sets."""
    out = fabricate_run(root / route / leave_out, experiment, 0, 0.5, "comparison=dev_routing",
                        "arch=slots_attention", f"+routing={route}", "model.optimizer.lr=0.003", f"leave_out={leave_out}")
    file = out / "results.json"
    record = json.loads(file.read_text())
    for split, metrics in record["metrics"].items():
        if "generalization" in split:
            metrics["free_running"] |= {f"slot_acc/{slot}": value for slot, value in slots.items()}
    file.write_text(json.dumps(record))
    return out


def test_the_routing_search_sweeps_three_routes_on_the_dev_leave_outs_only():
    jobs = swept_jobs("comparison=dev_routing")
    assert len(jobs) == 3 * len(DEV_TUNING_CONDITIONS) * len(DEV_GRID_LEAVE_OUTS)
    assert {j[3] for j in jobs} == {"+routing=vision", "+routing=joints", "+routing=both"}
    assert {j[4] for j in jobs} == {f"leave_out={n}" for n in DEV_GRID_LEAVE_OUTS}
    cfg = composed("comparison=dev_routing", *jobs[0])
    assert OmegaConf.to_container(cfg.model.prior) == {"action": ["vision"], "colour": ["vision"], "object": ["vision"]}
    assert cfg.grid.run == f"routing_vision/{DEV_GRID_LEAVE_OUTS[0]}/{DEV_TUNING_CONDITIONS[0]}/seed_0"


def test_each_slot_keeps_the_route_its_word_generalizes_best_under_and_a_test_leave_out_stops_it(tmp_path: Path):
    """The action word generalizes best from the joints, colour from vision; the object ties
    between vision and both, so it keeps both (no restriction without evidence)."""
    accuracies = {"vision": {"action": 0.1, "colour": 0.9, "object": 0.8},
                  "joints": {"action": 0.8, "colour": 0.2, "object": 0.1},
                  "both": {"action": 0.2, "colour": 0.7, "object": 0.8}}
    for route, slots in accuracies.items():
        for name in DEV_GRID_LEAVE_OUTS:
            for experiment in DEV_TUNING_CONDITIONS:
                fabricate_candidate(tmp_path / "search", route, experiment, name, slots)
    table = build_dev_routing_table([tmp_path / "search"])
    assert table.selection() == {"action": ["joints"], "colour": ["vision"], "object": ["joints", "vision"]}
    assert table.score(("joints",), "action") == pytest.approx(0.8)
    assert table.score(("joints", "vision"), SENTENCE) == pytest.approx(0.5 - 0.1)  # V2's offset: -0.2
    run_cli("tools/make_table.py", str(tmp_path / "search"), "--dev-routing", "--out", str(tmp_path / "table"))
    written = (tmp_path / "table" / "dev_routing_table.md").read_text()
    assert "| action | " in written and "action reads joints; colour reads vision; object reads joints + vision" in written

    fabricate_candidate(tmp_path / "search", "joints", "v1_c1_o4_a4", "left_bottle_ring", accuracies["joints"])
    with pytest.raises(ProtocolError, match="test leave-out 'left_bottle_ring'"):
        build_dev_routing_table([tmp_path / "search"])


def test_a_candidate_that_routes_its_slots_differently_is_refused(tmp_path: Path):
    out = fabricate_candidate(tmp_path, "vision", "v1_c1_o4_a4", DEV_GRID_LEAVE_OUTS[0], {})
    record = json.loads((out / "results.json").read_text())
    record["config"]["model"]["prior"]["action"] = ["joints"]
    (out / "results.json").write_text(json.dumps(record))
    with pytest.raises(ValueError, match="routes the slots differently"):
        build_dev_routing_table([tmp_path])


def test_the_selected_architecture_reads_what_the_committed_search_selects():
    """conf/arch/slots_selected_attention.yaml is the search's result, not a hand-made routing:
    its prior and learning rate are what the committed runs under COMMITTED select and used."""
    table = build_dev_routing_table([COMMITTED])
    assert table.selection() is not None, f"the committed routing search under {COMMITTED} is not complete"
    cfg = composed(SELECTED)
    prior = {slot: sorted(route) for slot, route in OmegaConf.to_container(cfg.model.prior).items()}
    assert prior == table.selection()
    searched = {json.loads(f.read_text())["config"]["model"]["optimizer"]["lr"] for f in COMMITTED.rglob("results.json")}
    assert searched == {cfg.model.optimizer.lr}
