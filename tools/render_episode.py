"""Render one described interaction to a GIF and a PNG contact sheet: a first look at the data.

    python tools/render_episode.py --action "pushed left" --colour yellow --object banana \
        --distractor "red ring" --seed 0 --size 398x224 --out outputs/episode
"""

from __future__ import annotations

import argparse
import logging
import time

from mmlang.envs import ScriptedController, TabletopEnv
from mmlang.envs.recording import record
from mmlang.keys import PIXELS, WORD
from mmlang.sim.world import CameraConfig, WorldConfig
from mmlang.visualize import contact_sheet, write_gif


def parse_size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size {text!r} is not WIDTHxHEIGHT, e.g. 398x224") from None
    return width, height


def parse_distractor(text: str) -> tuple[str, str]:
    parts = text.split()
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"distractor {text!r} is not 'COLOUR OBJECT', e.g. 'red ring'")
    return parts[0], parts[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--action", default="pushed left")
    parser.add_argument("--colour", default="yellow")
    parser.add_argument("--object", default="banana")
    parser.add_argument("--distractor", type=parse_distractor, default=None, help="e.g. 'red ring'")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=parse_size, default=(398, 224), help="WIDTHxHEIGHT")
    parser.add_argument("--out", default="outputs/episode", help="path prefix of the .gif and .png")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")

    world = WorldConfig(camera=CameraConfig(width=args.size[0], height=args.size[1]))
    env = TabletopEnv(world)
    interaction = (args.action, args.colour, args.object)
    start = time.perf_counter()
    rec = record(env, ScriptedController(world), interaction, args.distractor, args.seed)
    frames, words = rec.frames[PIXELS].numpy(), rec.frames[WORD].tolist()
    title = " ".join(interaction) + (f"  (distractor: {' '.join(args.distractor)})" if args.distractor else "")
    gif = write_gif(frames, words, f"{args.out}.gif", fps=world.fps)
    sheet = contact_sheet([(title, frames, words)], f"{args.out}.png")
    print(f"{title}: {len(frames)} frames, {rec.attempts} attempt(s) {rec.failures or ''}"
          f" in {time.perf_counter() - start:.1f} s -> {gif}, {sheet}")


if __name__ == "__main__":
    main()
