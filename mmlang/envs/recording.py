"""Recording described interactions: roll the scripted controller out, retrying failures.

An environment built with ``overlap_rendering=True`` draws each frame while the next one is
simulated; its pictures arrive a step late and are put back in place here.

A failed attempt (the outcome check says the action did not happen) is discarded and
retried with a fresh placement; it is never recorded as a success.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase

from mmlang.envs.scripted import ScriptedController
from mmlang.envs.tabletop_env import TabletopEnv
from mmlang.keys import DISTRACTOR, EPISODE_SEED, GRIPPER, INTERACTION, JOINTS, OBJECT_POSE, PIXELS, PREVIOUS_PIXELS, SUCCESS, WORD
from mmlang.language import Appearance, distractor_ids, sentence_ids
from mmlang.seeding import stable_hash

#: Per-frame keys kept in a recorded episode.
FRAME_KEYS = (PIXELS, JOINTS, GRIPPER, WORD, OBJECT_POSE)


class InteractionFailed(RuntimeError):
    """Every attempt at an interaction failed its outcome check."""


@dataclass
class Recording:
    """One successful episode (frames stacked along time) and how many attempts it took."""

    frames: TensorDictBase
    attempts: int
    failures: list[str]


def attempt_seed(episode_seed: int, attempt: int) -> int:
    """Seed of retry ``attempt`` of an episode: a stable hash, independent of the process."""
    return stable_hash("attempt", episode_seed, attempt)


def _frames(env: TabletopEnv, rollout: TensorDictBase) -> TensorDictBase:
    """The episode's frames (the reset's and every step's) stacked along time, pictures in place."""
    keys = [key for key in FRAME_KEYS if key != PIXELS]
    frames = torch.cat([rollout[:1].select(*keys), rollout["next"].select(*keys)], dim=0)
    if env.overlap_rendering:  # each step carried the frame before it; the last comes after
        pixels = torch.cat([rollout["next", PREVIOUS_PIXELS], env.final_pixels()[None]], dim=0)
    else:
        pixels = torch.cat([rollout[:1][PIXELS], rollout["next", PIXELS]], dim=0)
    frames.set(PIXELS, pixels)
    return frames


def record(env: TabletopEnv, controller: ScriptedController, interaction: Sequence[str],
           distractor: Appearance | None = None, episode_seed: int = 0,
           max_attempts: int = 20) -> Recording:
    """Record one interaction; raises ``InteractionFailed`` after ``max_attempts`` failures."""
    ids = torch.tensor(sentence_ids(*interaction), dtype=torch.int64)
    distractor_words = torch.tensor(distractor_ids(distractor), dtype=torch.int64)
    failures: list[str] = []
    for attempt in range(max_attempts):
        start = TensorDict({INTERACTION: ids, DISTRACTOR: distractor_words,
                            EPISODE_SEED: torch.tensor(attempt_seed(episode_seed, attempt))}, batch_size=[])
        rollout = env.rollout(env.max_frames, controller, tensordict=env.reset(start), auto_reset=False,
                              break_when_any_done=True)
        last = rollout[-1]["next"]
        if bool(last[SUCCESS].item()) and bool(last["terminated"].item()):
            frames = _frames(env, rollout)
            return Recording(frames=frames, attempts=attempt + 1, failures=failures)
        failures.append(env.failure_reason or "episode truncated")
    raise InteractionFailed(f"{' '.join(interaction)} failed {max_attempts} attempts: {failures[-3:]}")
