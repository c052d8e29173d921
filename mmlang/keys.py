"""The names of the entries that episodes, datasets and batches carry, each written once.

The environment emits them, datasets store them, loaders serve them and the model reads them:
every module imports the name from here, so a key is spelled in one place.
"""

from __future__ import annotations

# --- per frame (a dataset adds the episode axis first, a batch the batch axis) -----------
#: Camera frame, ``[H, W, 3]`` uint8.
PIXELS = "pixels"
#: The arm's six joint readings in degrees (``mmlang.sim.arm``), ``[6]`` float32.
JOINTS = "joints"
#: The teacher's word id heard at this frame (n/a while the arm moves), int64.
WORD = "word"
#: True on the frames of the episode, False on the padding after its end.
MASK = "mask"

# --- per episode ---------------------------------------------------------------------------
#: Word ids (action, colour, object) of the interaction shown, ``[3]`` int64.
INTERACTION = "interaction"
#: Word ids (colour, object) of the second object on the table, or (n/a, n/a), ``[2]`` int64.
DISTRACTOR = "distractor"
#: Number of frames of the episode.
LENGTH = "length"
#: How many recording attempts the episode took (failed ones are discarded).
ATTEMPTS = "attempts"
#: CRC32 of everything the episode stores but its pixels (joints, words, mask, interaction,
#: distractor, length, attempts), checked on every load, also once the pixels are dropped.
CHECKSUM = "checksum"
#: CRC32 of the episode's frames, checked on load while the split has its pixels, and against
#: the frames rendered again when they are restored.
PIXELS_CHECKSUM = "pixels_checksum"
#: The episode's slot is completely written (datasets and feature caches are resumable).
DONE = "done"

# --- environment only: the rollout's state, not stored --------------------------------------
GRIPPER = "gripper"
FRAME = "frame"
OBJECT_POSE = "object_pose"
EPISODE_SEED = "episode_seed"
SUCCESS = "success"
#: The previous frame's camera picture, in place of ``PIXELS`` when the environment overlaps
#: rendering with simulation (``TabletopEnv(overlap_rendering=True)``).
PREVIOUS_PIXELS = "previous_pixels"

# --- made by the model, never in a dataset ------------------------------------------------
#: The word fed back at each frame (``[B, T]`` int64; ``NO_WORD`` of the language encoder
#: gives an all-zero one-hot).
WORD_INPUT = "word_input"
#: Which word slots are asked for (``[B, T, 3]`` bool, ``mmlang.language.SLOTS`` order).
SLOT_MASK = "slot_mask"

#: Every array a dataset split holds (a feature cache adds its own beside them).
SPLIT_KEYS: frozenset[str] = frozenset({PIXELS, JOINTS, WORD, MASK, INTERACTION, DISTRACTOR, LENGTH, ATTEMPTS,
                                        CHECKSUM, PIXELS_CHECKSUM, DONE})
#: Split arrays with one value per episode; all others have a time axis.
EPISODE_KEYS: frozenset[str] = frozenset({INTERACTION, DISTRACTOR, LENGTH, ATTEMPTS, CHECKSUM, PIXELS_CHECKSUM, DONE})
#: The arrays ``CHECKSUM`` covers, in the order it reads them.
RECORD_KEYS: tuple[str, ...] = (JOINTS, WORD, MASK, INTERACTION, DISTRACTOR, LENGTH, ATTEMPTS)
#: What the model learns from and is scored on, besides its encoders' inputs.
TARGET_KEYS: tuple[str, ...] = (WORD, MASK, INTERACTION)
#: What every batch carries, whatever the model's encoders read.
BATCH_KEYS: tuple[str, ...] = (*TARGET_KEYS, DISTRACTOR, LENGTH)
