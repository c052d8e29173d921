"""The teacher's language: the study's 21-word vocabulary, its word slots and word timing.

The vocabulary order is the study's one-hot order; every dataset and model indexes words by
their position here, so it must never be reordered.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Iterable, Sequence
from typing import Any, NamedTuple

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


#: An object as it appears on the table: (colour, object).
Appearance = tuple[str, str]


class Interaction(NamedTuple):
    """One interaction, in the teacher's word order: action, colour, object."""

    action: str
    colour: str
    obj: str

    @property
    def sentence(self) -> str:
        """The teacher's sentence as text, e.g. "pushed left yellow banana"."""
        return " ".join(self)

    @property
    def ids(self) -> tuple[int, int, int]:
        """Word ids of the sentence, in spoken order."""
        return sentence_ids(*self)

    @property
    def appearance(self) -> Appearance:
        """The acted-on object as it looks: (colour, object)."""
        return self.colour, self.obj

    @classmethod
    def of(cls, item: Iterable[Any]) -> Interaction:
        """Interaction from 3 words or 3 word ids (action, colour, object), validated.

        Word ids may be any integer type (Python, numpy or 0-d torch integers), so loaded
        datasets can be checked without converting them first.
        """
        bad = ValueError(f"expected 3 words or 3 word ids (action, colour, object), got {item!r}")
        try:
            values = [] if isinstance(item, str) else list(item)
        except TypeError:
            raise bad from None
        if len(values) != 3:
            raise bad
        if all(isinstance(w, str) for w in values):
            words = tuple(values)
        else:
            try:
                ids = [operator.index(w) for w in values]
            except TypeError:
                raise bad from None
            if not all(0 <= i < len(VOCABULARY) for i in ids):
                raise ValueError(f"word ids {ids} out of range 0..{len(VOCABULARY) - 1}")
            words = tuple(VOCABULARY[i] for i in ids)
        sentence_ids(*words)  # raises on a word of the wrong kind, listing the valid ones
        return cls(*words)


def distractor_ids(distractor: Appearance | None) -> tuple[int, int]:
    """Word ids (colour, object) of a second object on the table; (n/a, n/a) for none."""
    return (NA, NA) if distractor is None else (word_id(distractor[0], "colour"), word_id(distractor[1], "object"))


def distractor_from_ids(ids: Sequence[int]) -> Appearance | None:
    """The inverse of ``distractor_ids``: (colour, object) words, or None for (n/a, n/a)."""
    colour, obj = (int(i) for i in ids)
    return None if obj == NA else (VOCABULARY[colour], VOCABULARY[obj])
