"""The decoding rules and accuracies of produced language, pinned on hand-made sequences,
and their mean and spread over repeated runs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import torch

from mmlang.language import NA, WORD_ID
from mmlang.metrics import PAD, LanguageMetrics, decode_sentences, decode_words, frame_accuracy, sentence_match, slot_match
from mmlang.records import load_runs
from mmlang.reporting.repeats import markdown_table, plot_summary, summarize

PUSHED_LEFT, YELLOW, BANANA = WORD_ID["pushed left"], WORD_ID["yellow"], WORD_ID["banana"]
RED = WORD_ID["red"]
assert (PUSHED_LEFT, YELLOW, BANANA) == (3, 18, 7)
TARGET = [0, 0, 3, 3, 3, 18, 18, 7, 7, 7]


def sentence_ok(pred: list[int], target: list[int] = TARGET) -> bool:
    p, t = torch.tensor([pred]), torch.tensor([target])
    return bool(sentence_match(decode_sentences(p)[0], decode_sentences(t)[0])[0])


def test_decode_merges_runs_and_drops_na() -> None:
    assert decode_words(TARGET) == [3, 18, 7]
    assert decode_words([3, 18, 7]) == [3, 18, 7]  # words without n/a between them
    assert decode_words([0, 0, 0]) == []


def test_decode_merges_runs_before_dropping_na() -> None:
    """A word interrupted by an n/a frame is said twice."""
    assert decode_words([3, 3, 0, 3]) == [3, 3]
    assert decode_words([0, 3, 0, 18, 18, 0, 7]) == [3, 18, 7]


def test_early_and_late_words_still_give_the_sentence() -> None:
    assert sentence_ok([0, 3, 3, 3, 18, 18, 7, 7, 7, 0])  # one frame early
    assert sentence_ok([0, 0, 0, 3, 3, 3, 18, 18, 7, 7])  # one frame late
    assert sentence_ok([0, 0, 3, 18, 18, 18, 18, 18, 18, 7])  # lengths don't matter


def test_wrong_sentences() -> None:
    assert not sentence_ok([0, 0, 3, 0, 3, 18, 18, 7, 7, 7])  # split word: said twice
    assert not sentence_ok([0, 0, 3, 3, 3, 18, 18, 7, 7, 15])  # extra word
    assert not sentence_ok([0, 0, 3, 3, 3, 18, 18, 0, 0, 0])  # missing word
    assert not sentence_ok([0, 0, 18, 18, 3, 3, 3, 7, 7, 7])  # wrong order
    assert not sentence_ok([0] * 10)  # silence


def test_padding_frames_are_ignored() -> None:
    pred = torch.tensor([[0, 3, 3, 18, 18, 7, 7, 15, 15]])
    mask = torch.tensor([[True] * 7 + [False] * 2])
    words, lengths = decode_sentences(pred, mask)
    assert words[0].tolist() == [3, 18, 7] + [PAD] * 6
    assert lengths.tolist() == [3]


def test_slot_match_needs_exactly_one_right_word_per_slot() -> None:
    target = decode_sentences(torch.tensor([TARGET] * 4))[0]
    pred = decode_sentences(
        torch.tensor(
            [
                [0, 0, 3, 3, 3, 15, 15, 7, 7, 7],  # wrong colour
                [0, 0, 3, 3, 18, 15, 15, 7, 7, 7],  # two colours
                [0, 0, 7, 7, 7, 18, 18, 3, 3, 3],  # words swapped: each slot right, sentence wrong
                [0, 0, 0, 0, 0, 18, 18, 7, 7, 7],  # no action
            ]
        )
    )[0]
    correct, present = slot_match(pred, target)
    assert present.all()
    assert correct.tolist() == [[True, False, True], [True, False, True], [True, True, True], [False, True, True]]
    assert sentence_match(pred, target).tolist() == [False, False, False, False]


def test_masked_slot_is_expected_silent() -> None:
    """Colour masked: the target says "pushed left banana"; saying the colour is wrong."""
    target = torch.tensor([[0, 0, 3, 3, 3, 0, 0, 7, 7, 7]] * 2)
    pred = torch.tensor([[0, 3, 3, 0, 0, 0, 7, 7, 7, 0], [0, 0, 3, 3, 3, 18, 18, 7, 7, 7]])
    metric = LanguageMetrics()
    metric.update(pred, target, torch.ones_like(target, dtype=torch.bool))
    out = metric.compute()
    assert out["sentence_acc"] == 0.5
    assert out["slot_acc/action"] == 1 and out["slot_acc/object"] == 1
    assert math.isnan(out["slot_acc/colour"])  # no target has a colour


def test_frame_accuracies_and_confusion() -> None:
    target = torch.tensor([TARGET, TARGET])
    pred = torch.tensor([[0, 3, 3, 3, 18, 18, 7, 7, 7, 0], TARGET])  # first: one frame early
    mask = torch.ones_like(target, dtype=torch.bool)
    mask[1, 8:] = False
    metric = LanguageMetrics()
    metric.update(pred, target, mask, torch.tensor([[3, 18, 7], [3, 18, 7]]))
    out = metric.compute()
    # Row 0: 4 wrong frames of 10; row 1: 8 valid frames, all right.
    assert out["frame_acc"] == pytest.approx(14 / 18)
    assert frame_accuracy(pred, target, mask) == pytest.approx(14 / 18)
    assert out["word_frame_acc"] == pytest.approx((5 + 6) / (8 + 6))
    confusion = out["confusion"]
    assert confusion.sum() == 18 and confusion.trace() == 14
    assert confusion[NA, 3] == 1 and confusion[3, 18] == 1 and confusion[7, NA] == 1
    assert out["sentence_acc"] == 1.0  # the early sentence is still right
    assert out["interaction_acc/pushed_left_yellow_banana"] == 1.0
    assert out["n_sentences"] == 2


def test_metric_accumulates_over_batches_per_interaction() -> None:
    target = torch.tensor([TARGET, [0, 0, 3, 3, 3, 15, 15, 7, 7, 7]])
    pred = torch.tensor([TARGET, TARGET])  # second says yellow for red
    interaction = torch.tensor([[3, 18, 7], [3, 15, 7]])
    mask = torch.ones_like(target, dtype=torch.bool)
    whole, split = LanguageMetrics(), LanguageMetrics()
    whole.update(pred, target, mask, interaction)
    for i in range(2):
        split.update(pred[i : i + 1], target[i : i + 1], mask[i : i + 1], interaction[i : i + 1])
    a, b = whole.compute(), split.compute()
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert a["interaction_acc/pushed_left_yellow_banana"] == 1.0
    assert a["interaction_acc/pushed_left_red_banana"] == 0.0
    assert a["slot_acc/colour"] == 0.5 and a["sentence_acc"] == 0.5
    whole.reset()
    with pytest.warns(UserWarning, match="before the ``update``"):
        assert math.isnan(whole.compute()["sentence_acc"])


# --------------------------------------------------------------------------- repeated runs


def write_run(directory: Path, seed: int, gen_acc: float, **config: object) -> Path:
    """A run folder with a results.json laid out as the study report writes it."""
    out = directory / f"run{seed}"
    out.mkdir()
    payload = {
        "metrics": {"test_generalization_v1": {"free_running": {"sentence_acc": gen_acc, "frame_acc": 0.9}}},
        "config": {"seed": seed, "paths": {"output_dir": str(out)},
                   "callbacks": {"best_checkpoint": {"dirpath": f"{out}/checkpoints"}},
                   "model": {"hidden_size": 256}, **config},
    }
    (out / "results.json").write_text(json.dumps(payload))
    return out


def test_repeats_give_mean_and_sample_std(tmp_path: Path) -> None:
    runs = [write_run(tmp_path, seed, acc) for seed, acc in [(0, 0.2), (1, 0.3), (2, 0.4)]]
    spread = summarize(load_runs(runs))["test_generalization_v1"]["free_running"]
    assert spread.n == 3 and math.isclose(spread.mean, 0.3) and math.isclose(spread.std, 0.1)
    assert "| free_running | 30.0 ± 10.0 |" in markdown_table(summarize(load_runs(runs)))
    assert plot_summary(summarize(load_runs(runs)), tmp_path / "summary.png").stat().st_size > 0
    single = summarize(load_runs(runs[:1]))["test_generalization_v1"]["free_running"]
    assert math.isnan(single.std) and single.percent() == "20.0"


def test_runs_of_other_experiments_are_refused(tmp_path: Path) -> None:
    a = write_run(tmp_path, 0, 0.2)
    b = write_run(tmp_path, 1, 0.3, model={"hidden_size": 128})
    with pytest.raises(ValueError, match=r"model\.hidden_size"):
        summarize(load_runs([a, b]))
    with pytest.raises(FileNotFoundError, match="results.json"):
        load_runs([tmp_path / "missing"])


def test_grouped_bars_draw_every_series_or_refuse(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each series gets its own colour and legend entry; more series than colours is refused
    rather than silently dropping the last ones."""
    from mmlang.visualize import SERIES_COLOURS, BarSeries, grouped_accuracy_bars, plt

    series = {f"arch{k}": BarSeries([0.1 * k, math.nan], [f"{k}", "missing"]) for k in range(len(SERIES_COLOURS))}
    legends = []
    monkeypatch.setattr(plt.Axes, "legend", lambda ax, *a, **kw: legends.append(ax.get_legend_handles_labels()[1]))
    assert grouped_accuracy_bars(tmp_path / "bars.png", ["a", "b"], series, "accuracy").stat().st_size > 0
    assert legends == [list(series)]
    with pytest.raises(ValueError, match=f"{len(SERIES_COLOURS) + 1} series, but colours for {len(SERIES_COLOURS)}"):
        grouped_accuracy_bars(tmp_path / "more.png", ["a", "b"], {**series, "one more": series["arch0"]}, "accuracy")


def test_a_stamped_figure_keeps_the_plot_and_adds_the_stamp_beneath(tmp_path: Path) -> None:
    """stamp_figure keeps every pixel of the plot and writes the stamp in a band below it, as
    many lines as the width needs; an empty stamp leaves the file untouched."""
    import numpy as np
    from PIL import Image

    from mmlang.visualize import accuracy_bars, stamp_figure

    plot = accuracy_bars(tmp_path / "bars.png", ["a", "b"], [0.2, 0.9], ["20", "90"], "accuracy")
    before = np.asarray(Image.open(plot).convert("RGB"))
    unchanged = plot.read_bytes()
    assert stamp_figure(plot, "").read_bytes() == unchanged
    short, long = tmp_path / "short.png", tmp_path / "long.png"
    short.write_bytes(unchanged)
    long.write_bytes(unchanged)
    stamp_figure(short, "measured at 0123456 · AMD EPYC, 2 cores, no GPU · 2026-12-17")
    stamp_figure(long, " · ".join(["measured 90 runs at 0123456 (45), 89abcde (45)"] * 8))
    stamped, longer = (np.asarray(Image.open(p).convert("RGB")) for p in (short, long))
    assert (stamped[: before.shape[0]] == before).all() and stamped.shape[1] == before.shape[1]
    band = stamped[before.shape[0]:]
    assert 0 < band.shape[0] < longer.shape[0] - before.shape[0]  # the long stamp wraps onto more lines
    assert (band < 200).any() and (band[:, -5:] == 255).all()  # text in the band, written from the left
