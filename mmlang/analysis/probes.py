"""Linear probes of recorded states: which of action, colour and object a network's state holds,
at each phase of an episode and at each frame relative to the sentence, and how factorized it is.

Every probe is ``mmlang.metrics.probe.fit_probe`` (a standardising multinomial logistic
regression; its L2 weight decay, the inverse of C, chosen on held-out *train* episodes), fitted
on the train set's states and scored on each other analysed set. Train holds only training
combinations, so a probe scored on a generalization set (whose interactions are all held out)
reads combinations it never saw.

**Factorization score** of a factor (action, colour or object) at a phase, on a generalization
set: ``(acc_held_out - chance) / (acc_val - chance)``, where ``acc_held_out`` is the probe's
accuracy on the generalization set, ``acc_val`` its accuracy on val (the same training
combinations, other episodes) and ``chance`` one over the number of the factor's values in
train. 1: the factor is read off unseen combinations as well as off trained ones (the state
codes it apart from the other two); 0: no better than chance on unseen combinations (the state
codes it only through the combination); ``None`` where val itself is at or below chance, so
there is nothing to transfer. The summary takes each factor at ``before_<factor>``, the state
from which the network has to say that word.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass

from torch import Tensor

from mmlang.analysis.states import PHASES, Recording
from mmlang.data.conditions import TEST_SPLITS, TRAIN, VAL
from mmlang.language import SLOTS, VOCABULARY
from mmlang.metrics.probe import HELD_OUT, FrameSample, fit_probe, probe_accuracy

#: The distractor's words a V2 scene records (``keys.DISTRACTOR``), in its column order.
DISTRACTOR_FACTORS: tuple[str, ...] = ("colour", "object")
#: The sets whose interactions are all held out of training.
GENERALIZATION_SETS: tuple[str, ...] = tuple(s for s in TEST_SPLITS if "generalization" in s)


@dataclass(frozen=True)
class SlotProbe:
    """One factor's probe at one selection of frames: its accuracy on each scored set (None
    where the set has no such frame), frames scored, chance and the chosen weight decay."""

    slot: str
    accuracy: dict[str, float | None]
    frames: dict[str, int]
    train_frames: int
    chance: float
    weight_decay: float


def sample(recording: Recording, state: str, rows: Tensor) -> FrameSample:
    """The recording's ``state`` at ``rows`` (bool ``[N]``) as a probe's frame sample."""
    return FrameSample(recording.states[state][rows], recording.labels[rows], recording.episode[rows])


def probe_rows(train: Recording, scored: Mapping[str, Recording], state: str,
               select: Callable[[Recording], Tensor], steps: int) -> list[SlotProbe]:
    """A probe per factor on the train frames ``select`` picks, scored on the frames it picks in
    each ``scored`` set."""
    fitted_on = sample(train, state, select(train))
    samples = {name: sample(r, state, select(r)) for name, r in scored.items()}
    return [_probe(slot, fitted_on, samples, column, steps) for column, slot in enumerate(SLOTS)]


def _probe(name: str, fitted_on: FrameSample, samples: Mapping[str, FrameSample], column: int,
           steps: int) -> SlotProbe:
    """The probe of label ``column`` fitted on ``fitted_on``, scored on each of ``samples``."""
    classifier, weight_decay = fit_probe(fitted_on, column, len(VOCABULARY), steps)
    accuracy = {set_name: probe_accuracy(classifier, s.features, s.words[:, column]) if len(s.words) else None
                for set_name, s in samples.items()}
    return SlotProbe(name, accuracy, {set_name: len(s.words) for set_name, s in samples.items()},
                     len(fitted_on.words), 1 / len(fitted_on.words[:, column].unique()), weight_decay)


def distractor_probes(train: Recording, scored: Mapping[str, Recording], state: str,
                      distractors: Mapping[str, Tensor], steps: int) -> list[SlotProbe]:
    """In scenes with a distractor (V2): probes of the distractor's colour and object
    (``distractors[set]``: ``[episodes, 2]`` word ids) at ``before_colour`` and ``before_object``,
    the frames from which the network has to say the target's. Beside the target's probes at
    the same frames, they say which object's words the state holds there. ``distractors`` has
    train and every scored set."""
    probes = []
    for column, factor in enumerate(DISTRACTOR_FACTORS):
        def pick(r: Recording, set_name: str) -> FrameSample:
            rows = r.phase[f"before_{factor}"]
            return FrameSample(r.states[state][rows], distractors[set_name][r.episode[rows]], r.episode[rows])

        samples = {name: pick(r, name) for name, r in scored.items()}
        probes.append(_probe(f"distractor_{factor}", pick(train, TRAIN), samples, column, steps))
    return probes


def phase_probes(train: Recording, scored: Mapping[str, Recording], state: str, steps: int,
                 motion_every: int) -> dict[str, list[SlotProbe]]:
    """Probes at each phase (``mmlang.analysis.states.PHASES``); train's motion frames are
    thinned to every ``motion_every``-th of each episode (its frames are many and alike)."""
    if motion_every < 1:
        raise ValueError(f"motion_every={motion_every} must be at least 1 (1: every motion frame)")

    def select(phase: str) -> Callable[[Recording], Tensor]:
        def rows(r: Recording) -> Tensor:
            thin = r is train and phase == "motion"
            return r.phase[phase] & ((r.frame % motion_every == 0) if thin else True)
        return rows

    return {phase: probe_rows(train, scored, state, select(phase), steps) for phase in PHASES}


def curve_probes(train: Recording, scored: Mapping[str, Recording], state: str, offsets: Sequence[int],
                 steps: int) -> dict[int, list[SlotProbe]]:
    """Probes at each frame ``offset`` from the first word (-1: the last motion frame), over the
    offsets at which train has frames to fit and to choose the weight decay on."""
    def fittable(offset: int) -> bool:  # held-out and other train episodes (fit_probe) have the frame
        held = train.episode[train.offset == offset] % HELD_OUT == 0
        return bool(held.any()) and not bool(held.all())

    present = [o for o in offsets if fittable(o)]
    return {o: probe_rows(train, scored, state, lambda r, o=o: r.offset == o, steps) for o in present}


def factorization(phases: Mapping[str, Sequence[SlotProbe]]) -> dict[str, dict[str, dict[str, float | None]]]:
    """``{generalization set: {phase: {factor: score}}}`` (module docstring) for every scored
    generalization set; empty when val or no generalization set was scored."""
    scores: dict[str, dict[str, dict[str, float | None]]] = {}
    for phase, probes in phases.items():
        for probe in probes:
            val = probe.accuracy.get(VAL)
            for name in GENERALIZATION_SETS:
                held_out = probe.accuracy.get(name)
                if val is None or held_out is None:
                    continue
                score = (held_out - probe.chance) / (val - probe.chance) if val > probe.chance else None
                scores.setdefault(name, {}).setdefault(phase, {})[probe.slot] = score
    return scores


def factorization_summary(scores: Mapping[str, Mapping[str, Mapping[str, float | None]]]) -> dict[str, dict[str, float | None]]:
    """Each factor's score at ``before_<factor>``, per generalization set."""
    return {name: {slot: by_phase.get(f"before_{slot}", {}).get(slot) for slot in SLOTS}
            for name, by_phase in scores.items()}


def as_json(probes: Mapping[object, Sequence[SlotProbe]]) -> dict[str, dict[str, dict]]:
    """``{selection: {factor: probe fields}}`` for analysis.json."""
    return {str(key): {p.slot: {k: v for k, v in asdict(p).items() if k != "slot"} for p in group}
            for key, group in probes.items()}
