"""Frame-wise, sentence-wise, per-slot and per-interaction accuracy of produced language.

Definitions (targets are the *masked* teacher words, so a masked slot is expected silent):

- frame accuracy: argmax == target over all valid frames; word-frame accuracy: the same over
  the valid frames whose target is not n/a.
- sentence accuracy: the decoded prediction (:mod:`mmlang.metrics.decoding`) equals the
  decoded target exactly: same words, same order, nothing extra, nothing missing.
- slot accuracy, per slot (action, colour, object), over sentences whose target has a word in
  that slot: the decoded prediction holds exactly one word of that slot's word class, and it
  is the target's word. Order and other slots are ignored.
- interaction accuracy: sentence accuracy per true interaction (action, colour, object).
- confusion matrix: frame-wise counts over all valid frames, rows = target word id,
  columns = predicted word id (row/column 0 is n/a, so early/late words show there).
"""

from __future__ import annotations

import torch
from torch import Tensor
from torchmetrics import Metric

from mmlang.language import SLOT_OF_WORD, SLOTS, VOCABULARY
from mmlang.metrics.decoding import PAD, decode_sentences, sentence_text

N_WORDS = len(VOCABULARY)


def frame_accuracy(pred: Tensor, target: Tensor, mask: Tensor) -> Tensor:
    """Share of valid frames (``mask``) whose predicted word id equals the target's."""
    return ((pred == target) & mask).sum() / mask.sum().clamp(min=1)


def sentence_match(pred_words: Tensor, target_words: Tensor) -> Tensor:
    """Exact match ``[B]`` of decoded sentences (``[B, T]`` tensors from ``decode_sentences``)."""
    return (pred_words == target_words).all(dim=1)


def slot_words(words: Tensor) -> tuple[Tensor, Tensor]:
    """Per slot, how many decoded words belong to it and which (valid where the count is 1).

    Returns ``(count, word)``, both ``[B, len(SLOTS)]``.
    """
    slot_of = torch.tensor(SLOT_OF_WORD, device=words.device)
    slot = torch.where(words == PAD, -1, slot_of[words.clamp(min=0)])
    in_slot = slot.unsqueeze(-1) == torch.arange(len(SLOTS), device=words.device)  # [B, T, S]
    count = in_slot.sum(dim=1)
    word = (words.clamp(min=0).unsqueeze(-1) * in_slot).sum(dim=1)
    return count, word


def slot_match(pred_words: Tensor, target_words: Tensor) -> tuple[Tensor, Tensor]:
    """Per-slot correctness ``[B, S]`` and which slots the target has ``[B, S]`` (see module doc)."""
    pred_count, pred_word = slot_words(pred_words)
    target_count, target_word = slot_words(target_words)
    present = target_count == 1
    return present & (pred_count == 1) & (pred_word == target_word), present


class LanguageMetrics(Metric):
    """All metrics of one (data set, language mode) pair, accumulated over batches.

    Every state is a sum, so the metric syncs across processes. ``compute()`` returns a flat
    dict: scalar tensors under ``frame_acc``, ``word_frame_acc``, ``sentence_acc``,
    ``slot_acc/<slot>``, ``interaction_acc/<sentence with _ for spaces>``, ``n_sentences``, and
    the ``confusion`` matrix ``[21, 21]``.
    """

    full_state_update = False
    #: The scalars ``compute()`` always returns (``interaction_acc/...`` depend on the data).
    SCALARS: tuple[str, ...] = ("frame_acc", "word_frame_acc", "sentence_acc", "n_sentences",
                                *(f"slot_acc/{slot}" for slot in SLOTS))

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.add_state("confusion", torch.zeros(N_WORDS, N_WORDS, dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("sentences", torch.zeros((), dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("sentences_correct", torch.zeros((), dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("slot_total", torch.zeros(len(SLOTS), dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("slot_correct", torch.zeros(len(SLOTS), dtype=torch.long), dist_reduce_fx="sum")
        # Interactions indexed by their three word ids as digits in base N_WORDS.
        self.add_state("interaction_total", torch.zeros(N_WORDS**3, dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("interaction_correct", torch.zeros(N_WORDS**3, dtype=torch.long), dist_reduce_fx="sum")

    def update(self, pred: Tensor, target: Tensor, mask: Tensor, interaction: Tensor | None = None) -> None:
        """Add a batch: frame-wise predicted and target word ids ``[B, T]``, valid frames
        ``mask`` ``[B, T]``, and optionally the true interactions ``[B, 3]`` (word ids)."""
        pairs = target[mask] * N_WORDS + pred[mask]
        self.confusion += torch.bincount(pairs, minlength=N_WORDS**2).reshape(N_WORDS, N_WORDS)
        pred_words, _ = decode_sentences(pred, mask)
        target_words, _ = decode_sentences(target, mask)
        correct = sentence_match(pred_words, target_words)
        self.sentences += correct.numel()
        self.sentences_correct += correct.sum()
        slot_ok, slot_present = slot_match(pred_words, target_words)
        self.slot_total += slot_present.sum(dim=0)
        self.slot_correct += slot_ok.sum(dim=0)
        if interaction is not None:
            index = (interaction[:, 0] * N_WORDS + interaction[:, 1]) * N_WORDS + interaction[:, 2]
            self.interaction_total += torch.bincount(index, minlength=N_WORDS**3)
            self.interaction_correct += torch.bincount(index[correct], minlength=N_WORDS**3)

    def compute(self) -> dict[str, Tensor]:
        """The metrics as a flat dict; an accuracy with nothing to count is NaN."""
        diagonal = self.confusion.diagonal()
        out = {
            "frame_acc": _ratio(diagonal.sum(), self.confusion.sum()),
            "word_frame_acc": _ratio(diagonal[1:].sum(), self.confusion[1:].sum()),
            "sentence_acc": _ratio(self.sentences_correct, self.sentences),
            "n_sentences": self.sentences.clone(),
        }
        for s, slot in enumerate(SLOTS):
            out[f"slot_acc/{slot}"] = _ratio(self.slot_correct[s], self.slot_total[s])
        for index in self.interaction_total.nonzero().flatten().tolist():
            words = (index // N_WORDS**2, index // N_WORDS % N_WORDS, index % N_WORDS)
            name = sentence_text(words).replace(" ", "_")
            out[f"interaction_acc/{name}"] = _ratio(self.interaction_correct[index], self.interaction_total[index])
        out["confusion"] = self.confusion.clone()
        return out


def _ratio(numerator: Tensor, denominator: Tensor) -> Tensor:
    return numerator.float() / denominator if denominator > 0 else torch.tensor(float("nan"), device=numerator.device)
