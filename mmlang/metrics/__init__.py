"""Metrics of produced language: sentence decoding and accuracies (see ``language_metrics``)."""

from mmlang.metrics.decoding import PAD, decode_sentences, decode_words, sentence_text
from mmlang.metrics.language_metrics import LanguageMetrics, frame_accuracy, sentence_match, slot_match

__all__ = [
    "PAD",
    "LanguageMetrics",
    "decode_sentences",
    "decode_words",
    "frame_accuracy",
    "sentence_match",
    "sentence_text",
    "slot_match",
]
