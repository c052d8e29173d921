"""The teacher's vocabulary and word timing: every dataset and model indexes by them."""

import pytest

from mmlang.language import NA, VOCABULARY, WORD_ID, sentence_ids, speech_schedule, word_id


def test_vocabulary_is_the_studys_21_words_in_order() -> None:
    assert VOCABULARY == (
        "n/a", "put down", "picked up", "pushed left", "pushed right", "dropped",
        "apple", "banana", "cup", "football", "book", "pylon", "bottle", "star", "ring",
        "red", "green", "blue", "yellow", "white", "brown",
    )
    assert NA == 0 and WORD_ID["ring"] == 14 and WORD_ID["brown"] == 20


def test_each_word_lasts_half_a_second_at_5_fps() -> None:
    sentence = sentence_ids("pushed left", "yellow", "banana")
    assert sentence == (3, 18, 7)
    # Frames at 0, .2, .4 s hear the action, .6, .8 the colour, 1.0, 1.2, 1.4 the object.
    assert speech_schedule(5.0, sentence) == [3, 3, 3, 18, 18, 7, 7, 7]
    assert speech_schedule(10.0, sentence) == [3] * 5 + [18] * 5 + [7] * 5


def test_unknown_words_name_the_valid_ones() -> None:
    with pytest.raises(ValueError, match="unknown colour 'purple'.*red, green"):
        word_id("purple", "colour")
    with pytest.raises(ValueError, match="unknown action 'jumped'"):
        sentence_ids("jumped", "red", "apple")
