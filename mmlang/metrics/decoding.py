"""From frame-wise word ids to the sentence a network (or the teacher) said.

The decoding rules are the contract of the headline metric, so they live in one place:

1. Only valid frames count; padding frames are read as n/a (padding comes at the end).
2. Runs of the same id over consecutive frames are merged into one word.
3. Then the n/a words are dropped.

Merging happens *before* dropping n/a, so a word interrupted by an n/a frame is said twice:
``[3, 3, 0, 3]`` decodes to ``[3, 3]``. A sentence never holds the same word twice in a row
(its three words belong to different slots), so such a repetition is a wrong sentence, and so
is a word said early or late only if it changes the decoded word sequence.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from mmlang.language import NA, VOCABULARY

#: Fill value of decoded word tensors after a sentence's last word.
PAD = -1


def decode_sentences(frames: Tensor, mask: Tensor | None = None) -> tuple[Tensor, Tensor]:
    """Decode a batch of frame-wise word ids ``[B, T]`` (valid frames ``mask``) into sentences.

    Returns ``(words, lengths)``: ``words`` is ``[B, T]`` with each sentence's word ids first
    and ``PAD`` after them (so two decoded batches of equal ``T`` compare element-wise), and
    ``lengths`` ``[B]`` the number of words.
    """
    if mask is not None:
        frames = frames.masked_fill(~mask, NA)
    starts = torch.ones_like(frames, dtype=torch.bool)
    starts[:, 1:] = frames[:, 1:] != frames[:, :-1]
    keep = starts & (frames != NA)
    lengths = keep.sum(dim=1)
    position = keep.cumsum(dim=1) - 1
    words = torch.full_like(frames, PAD)
    rows = torch.arange(frames.shape[0], device=frames.device).unsqueeze(1).expand_as(frames)
    words[rows[keep], position[keep]] = frames[keep]
    return words, lengths


def decode_words(frames: Sequence[int] | Tensor) -> list[int]:
    """Decode one sequence of frame-wise word ids (all valid) into its list of word ids."""
    words, lengths = decode_sentences(torch.as_tensor(frames, dtype=torch.long).reshape(1, -1))
    return words[0, : int(lengths[0])].tolist()


def sentence_text(word_ids: Sequence[int] | Tensor) -> str:
    """The words of a decoded sentence as text, e.g. ``"pushed left yellow banana"``."""
    return " ".join(VOCABULARY[int(i)] for i in word_ids if int(i) != PAD)
