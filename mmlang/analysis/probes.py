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
from mmlang.data.conditions import TEST_SPLITS, VAL
from mmlang.language import SLOTS, VOCABULARY
from mmlang.metrics.probe import HELD_OUT, FrameSample, fit_probe, probe_accuracy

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
    probes = []
    for column, slot in enumerate(SLOTS):
        classifier, weight_decay = fit_probe(fitted_on, column, len(VOCABULARY), steps)
        accuracy = {name: probe_accuracy(classifier, s.features, s.words[:, column]) if len(s.words) else None
                    for name, s in samples.items()}
        probes.append(SlotProbe(slot, accuracy, {name: len(s.words) for name, s in samples.items()},
                                len(fitted_on.words), 1 / len(fitted_on.words[:, column].unique()), weight_decay))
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
