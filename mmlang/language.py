"""The teacher's language: the study's 21-word vocabulary, its word slots and word timing.

The vocabulary order is the study's one-hot order; every dataset and model indexes words by
their position here, so it must never be reordered.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

VOCABULARY: tuple[str, ...] = (
    "n/a",
    "put down",
    "picked up",
    "pushed left",
    "pushed right",
    "dropped",
    "apple",
    "banana",
    "cup",
    "football",
    "book",
    "pylon",
    "bottle",
    "star",
    "ring",
    "red",
    "green",
    "blue",
    "yellow",
    "white",
    "brown",
)
NA = 0
WORD_ID: dict[str, int] = {word: i for i, word in enumerate(VOCABULARY)}

ACTION_WORDS: tuple[str, ...] = VOCABULARY[1:6]
OBJECT_WORDS: tuple[str, ...] = VOCABULARY[6:15]
COLOUR_WORDS: tuple[str, ...] = VOCABULARY[15:21]

#: The teacher's sentence order, and the slot index of each word kind.
SLOTS: tuple[str, ...] = ("action", "colour", "object")
SLOT_OF_WORD: tuple[int, ...] = tuple(
    -1 if w == "n/a" else (0 if w in ACTION_WORDS else 1 if w in COLOUR_WORDS else 2)
    for w in VOCABULARY
)

WORD_SECONDS = 0.5


def word_id(word: str, kind: str = "word") -> int:
    """Index of ``word`` in the vocabulary; unknown words fail with the list of valid ones."""
    allowed = {"word": VOCABULARY, "action": ACTION_WORDS, "colour": COLOUR_WORDS, "object": OBJECT_WORDS}[kind]
    if word not in allowed:
        raise ValueError(f"unknown {kind} {word!r}; valid {kind}s: {', '.join(allowed)}")
    return WORD_ID[word]


def sentence_ids(action: str, colour: str, obj: str) -> tuple[int, int, int]:
    """Word ids of the sentence the teacher says for an interaction, in spoken order."""
    return word_id(action, "action"), word_id(colour, "colour"), word_id(obj, "object")


def speech_schedule(fps: float, sentence: Sequence[int]) -> list[int]:
    """Word id heard at each frame after the motion: each word lasts ``WORD_SECONDS``.

    The k-th frame after the motion is heard at time ``k / fps`` after the motion ended; the
    word covering that instant is the one spoken. At 5 fps this gives the study's 3-2-3 frames.
    """
    n_frames = math.ceil(round(len(sentence) * WORD_SECONDS * fps, 6))
    return [sentence[min(int(round(k / fps, 9) // WORD_SECONDS), len(sentence) - 1)] for k in range(n_frames)]
