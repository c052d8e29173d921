"""The follow-up study's architecture (Volquardsen et al., ICANN 2022): encode the interaction's
frames, then decode the three words.

An encoder core reads the perception (vision and joints, no words) of every frame of the
episode; its output at the episode's last frame summarizes the interaction. A decoder LSTM cell,
started from that summary, says the sentence word by word, each step fed the previous word (the
teacher's in training and with ``teacher_forced``, its own otherwise). The sentence is always
all three words: the config sets the curriculum to three active slots.

The evaluation is the same as every model's: the decoded sentence is laid onto the episode's
last frames with the teacher's timing (``frames_per_word``, 3-2-3 at 5 fps), n/a before, so
sentence-wise metrics compare it with the truth; frame-wise accuracy then measures that timing
rule, not the model, and is not comparable with the frame-wise networks'.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import torch
from torch import Tensor, nn

from mmlang.keys import MASK, WORD
from mmlang.language import NA, VOCABULARY
from mmlang.metrics import decode_sentences
from mmlang.models.cores import RecurrentCore
from mmlang.models.encoders import Encoder
from mmlang.models.learner import MODES, Batch, LanguageLearner

#: The logit of n/a on the frames before the sentence (others 0): a near-certain n/a.
SILENT_LOGIT = 20.0


class EncoderDecoderNetwork(LanguageLearner):
    """Perception encoders -> encoder core over the frames -> decoder cell -> three words.

    Args:
        encoders: perception encoders only (no language input: the words are decoded).
        encoder_core: builds the frame encoder from ``in_features=``.
        decoder_size: the decoder cell's units.
        word_embedding: size of the fed-back word's embedding.
        frames_per_word: frames each word lasts on the episode's last frames (the teacher's timing).
        **shared: the other ``LanguageLearner`` arguments.
    """

    def __init__(self, encoders: Mapping[str, Encoder] | Sequence[Encoder], encoder_core: Callable[..., RecurrentCore],
                 decoder_size: int, word_embedding: int, frames_per_word: Sequence[int], **shared: Any) -> None:
        super().__init__(encoders, **shared)
        if self.feedback_encoders:
            raise ValueError(f"EncoderDecoderNetwork decodes the words itself: remove the word-reading encoders "
                             f"{self.feedback_encoders} from model.encoders")
        self.frames_per_word = [int(n) for n in frames_per_word]
        self.encoder_core = encoder_core(in_features=sum(e.out_features for e in self.encoders.values()))
        self.start = nn.Linear(self.encoder_core.out_features, 2 * decoder_size)
        self.embedding = nn.Embedding(len(VOCABULARY), word_embedding)
        self.decoder = nn.LSTMCell(word_embedding + self.encoder_core.out_features, decoder_size)
        self.head = nn.Linear(decoder_size, len(VOCABULARY))

    def forward(self, batch: Batch, mode: str = "teacher_forced", slot_mask: Tensor | None = None) -> Tensor:
        """Word logits per frame ``[B, T, 21]`` (see the module docstring); ``teacher_forced``
        feeds the teacher's words to the decoder, the other modes its own."""
        if mode not in MODES:
            raise ValueError(f"unknown language mode {mode!r}; valid: {', '.join(MODES)}")
        mask = batch[MASK]
        summary = self.summarize(batch)
        said = decode_sentences(batch[WORD], mask)[0][:, : len(self.frames_per_word)] if mode == "teacher_forced" else None
        words = self.decode(summary, said)
        return self._lay_out(words, mask)

    def summarize(self, batch: Batch) -> Tensor:
        """The encoder core's output at each episode's last frame ``[B, features]``."""
        x = torch.cat([self._encode(name, batch, {}) for name in self.encoders], dim=-1)
        y, _ = self.encoder_core(x)
        last = batch[MASK].sum(dim=1).clamp(min=1) - 1
        return y[torch.arange(y.shape[0], device=y.device), last]

    def decode(self, summary: Tensor, teacher: Tensor | None) -> Tensor:
        """Logits of each word of the sentence ``[B, words, 21]``; the step after word k is fed
        ``teacher[:, k]`` when given, else the decoder's own argmax."""
        h, c = self.start(summary).tanh().chunk(2, dim=-1)
        previous = torch.full((summary.shape[0],), NA, dtype=torch.long, device=summary.device)
        steps = []
        for k in range(len(self.frames_per_word)):
            h, c = self.decoder(torch.cat([self.embedding(previous), summary], dim=-1), (h, c))
            steps.append(self.head(h))
            previous = steps[-1].argmax(dim=-1) if teacher is None else teacher[:, k].clamp(min=0)
        return torch.stack(steps, dim=1)

    def state_modules(self) -> dict[str, nn.Module]:
        """The frame encoder core (the decoder's state is per word, not per frame)."""
        return {"encoder": self.encoder_core}

    def _lay_out(self, words: Tensor, mask: Tensor) -> Tensor:
        """The sentence's logits on the last frames of each episode, a confident n/a before."""
        batch_size, frames = mask.shape
        logits = torch.zeros(batch_size, frames, len(VOCABULARY), device=words.device, dtype=words.dtype)
        logits[..., NA] = SILENT_LOGIT
        slot_of_frame = torch.repeat_interleave(torch.arange(len(self.frames_per_word), device=words.device),
                                                torch.tensor(self.frames_per_word, device=words.device))
        end = mask.sum(dim=1)
        for i in range(batch_size):  # episodes differ in length; a short one keeps its last words
            n = min(len(slot_of_frame), int(end[i]))
            logits[i, end[i] - n : end[i]] = words[i, slot_of_frame[-n:]]
        return logits
