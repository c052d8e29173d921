"""Benchmarks behind the figures of docs/performance.md, each reported against its natural ceiling.

    python tools/benchmark.py generation --size 398x224 --episodes 6
    python tools/benchmark.py workers --size 128x72 --episodes 24
    python tools/benchmark.py alongside --size 128x72 --episodes 48
    python tools/benchmark.py training --episodes 64 --epochs 10
    python tools/benchmark.py profile --size 128x72 --episodes 40
    python tools/benchmark.py kernels --size 128x72 --episodes 12 --epochs 40
    python tools/benchmark.py backbone --size 128x72 --episodes 13     # pip install -e '.[bench]'
    python tools/benchmark.py condition --experiment grid/v1_c6_o4_a4 --scale large
    python tools/benchmark.py suite --tier fast

generation: recorded interactions (physics, IK, rendering), rendering in step and overlapped
    with the next frame's simulation, vs a render-only loop of the same scene at the same size
    and shader (the renderer's ceiling).
workers: dataset generation with 1 and 2 worker processes (scaling ratio), recorded frames/s
    against the render-only ceiling of the same scene and size, and how many of the machine's
    cores each setting keeps busy (CPU time of this process and its workers over wall time):
    a second worker can only add what one leaves idle.
alongside: generating a split with 2 workers and the default frozen backbone's features, cached
    in a second pass over the pixels or while the workers render (``generate(extractors=...)``),
    alternated over two rounds in fresh folders: wall times, the speed-up, and the ratio of the
    latter to generation alone (its ceiling: 1.0 would be features for free); and whether both
    caches hold the same bytes.
profile: where a recorded frame's time goes (cProfile over generating a split with one worker):
    physics substeps, IK solves, drive updates, rendering (its submission, and the wait for the
    picture that overlapping with the next frame's simulation did not hide), readback, scene
    building, writing to the memory-mapped split, and the Python overhead that is left.
training: frames/s of the Lightning module's training loop vs a plain PyTorch loop over the
    same model, loader and batches (same seed, no validation), with the conv encoder on pixels
    and with the default frozen backbone on its cached features.
kernels: what mmlang's CPU kernel pin (mmlang/kernels.py) costs: the default frozen backbone's
    frames/s (--episodes x 40 frames) and the default model's training steps/s (--epochs steps
    on batches of 32 of its cached-feature size), pinned, native and pinned on one thread, each
    in fresh processes (the switches act before torch loads), alternated in two rounds; and
    whether native kernels or one thread give the pinned run's bytes.
backbone: the default frozen backbone's read-out in PyTorch eager, torch.compile, ONNX Runtime and
    OpenVINO (fp32) on the same frames, alternated: frames/s against eager and against a ceiling
    (its FLOPs per frame over the cores' matrix-product peak, measured with native kernels),
    set-up time, how far each one's fp16 features lie from eager's and their digest (run it again
    with MMLANG_NATIVE_KERNELS=1 to see which runtimes the kernel pin reaches).
condition: one condition's training and validation splits at a scale (the study's episode counts:
    --scale large), made as train.py makes them with data.keep_pixels=false (the frozen features
    cached while the episodes are recorded, no pixels kept), each split in a fresh folder with
    its own worker pool: wall time, episodes/s, recorded frames/s against the render-only ceiling
    of the same frame size, cores busy and disk, per split and for the condition.
suite: the wall time of a test tier (the fast tier of the edit loop, or the full suite the README's
    test command runs) in a fresh pytest process, with how many tests passed, failed, were skipped.
Results are printed as a markdown table and appended to outputs/benchmarks.jsonl; --record FILE
also writes one with its provenance (the files under docs/benchmarks/ whose tables
docs/performance.md shows as generated blocks: mmlang/reporting/benchmarks.py).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from typing import TYPE_CHECKING

import torch

from mmlang.keys import LENGTH, MASK, WORD
from mmlang.memory import cpu_seconds
from mmlang.models.encoders.runtimes import ReadOutModule

if TYPE_CHECKING:
    from mmlang.sim.world import WorldConfig

RESULTS = Path("outputs/benchmarks.jsonl")


def parse_size(text: str) -> tuple[int, int]:
    width, height = (int(v) for v in text.lower().split("x"))
    return width, height


def bench_generation(size: tuple[int, int], episodes: int) -> dict:
    """Recording with rendering in step and overlapped with the next frame's simulation
    (``TabletopEnv(overlap_rendering=...)``), interleaved in rounds so both see the same machine."""
    from mmlang.envs import ScriptedController, TabletopEnv
    from mmlang.envs.recording import record
    from mmlang.sim.world import CameraConfig, WorldConfig

    world = WorldConfig(camera=CameraConfig(width=size[0], height=size[1]))
    controller = ScriptedController(world)
    actions = ("pushed left", "pushed right", "picked up", "put down")
    objects = ("banana", "cup", "football", "ring")
    result: dict = {"benchmark": "generation", "size": f"{size[0]}x{size[1]}", "shader": world.camera.shader,
                    "episodes": episodes}
    seconds, frames = {False: 0.0, True: 0.0}, {False: 0, True: 0}
    envs = {overlap: TabletopEnv(world, overlap_rendering=overlap) for overlap in (False, True)}
    for env in envs.values():
        record(env, controller, ("pushed left", "red", "cup"), None, 0)  # shader compilation, once per process
    rounds = 4
    for r in range(rounds):
        for overlap, env in envs.items():
            start = time.perf_counter()
            for i in range(r, episodes, rounds):
                rec = record(env, controller, (actions[i % 4], "blue", objects[i % 4]), None, i)
                frames[overlap] += rec.frames.shape[0]
            seconds[overlap] += time.perf_counter() - start
    render_fps = render_only_fps(world, max(60, frames[True] // 2))
    result["render_only_fps"] = render_fps
    for overlap, name in ((False, "in_step"), (True, "overlapped")):
        fps = frames[overlap] / seconds[overlap]
        result.update({f"{name}_frames_per_s": fps, f"{name}_interactions_per_s": episodes / seconds[overlap],
                       f"{name}_ratio_to_ceiling": fps / render_fps})
    return result


def render_only_fps(world: WorldConfig, frames: int = 200) -> float:
    """The renderer's ceiling: one scene with an object, rendered in a loop (all its threads).
    The object moves between two spots every frame, so each frame is really drawn (a picture
    of an unchanged scene is reused, ``Tabletop.render``)."""
    from mmlang.sim.engine import sapien
    from mmlang.sim.tabletop import Placement, Tabletop

    tabletop = Tabletop(world)
    (banana,) = tabletop.set_objects([Placement("banana", "yellow", 0.26, 0.0, 0.3)])
    spots = [sapien.Pose([0.26, y, banana.pose.p[2]], banana.pose.q) for y in (0.0, 0.01)]
    tabletop.render()  # shader compilation
    start = time.perf_counter()
    for i in range(frames):
        banana.set_pose(spots[i % 2])
        tabletop.render()
    return frames / (time.perf_counter() - start)


def bench_workers(size: tuple[int, int], episodes: int) -> dict:
    from mmlang.data.conditions import TRAIN, Condition
    from mmlang.data.generate import generate
    from mmlang.data.storage import SplitSpec, open_split, world_from_config

    condition = Condition(name="bench", actions=["pushed left", "pushed right", "picked up", "put down"],
                          visible_objects=1, colours={o: ["red", "blue"] for o in ("banana", "cup", "football", "ring")})
    spec = SplitSpec(condition, TRAIN, episodes, 0, world_from_config(*size))
    result = {"benchmark": "workers", "size": f"{size[0]}x{size[1]}", "episodes": episodes}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as root:
            start, cpu_start = time.perf_counter(), cpu_seconds()
            path = generate(spec, root, workers=workers, progress=False)
            seconds = time.perf_counter() - start  # process start and shader compilation included
            busy = (cpu_seconds() - cpu_start) / seconds
            frames = int(open_split(path)[LENGTH].sum())
        result[f"cores_busy_{workers}_worker"] = busy
        result[f"episodes_per_s_{workers}_worker"] = episodes / seconds
        result[f"frames_per_s_{workers}_worker"] = frames / seconds
    result["scaling"] = result["episodes_per_s_2_worker"] / result["episodes_per_s_1_worker"]
    result["render_only_fps"] = render_only_fps(spec.world)
    result["cores"] = os.cpu_count()
    result["ratio_2_workers_to_ceiling"] = result["frames_per_s_2_worker"] / result["render_only_fps"]
    return result


def bench_alongside(size: tuple[int, int], episodes: int) -> dict:
    from mmlang.data.conditions import TRAIN, Condition
    from mmlang.data.features import cache_directory, compute_features
    from mmlang.data.generate import generate
    from mmlang.data.storage import DATA_DIR, SplitSpec, world_from_config

    condition = Condition(name="bench", actions=["pushed left", "pushed right", "picked up", "put down"],
                          visible_objects=1, colours={o: ["red", "blue"] for o in ("banana", "cup", "football", "ring")})
    spec = SplitSpec(condition, TRAIN, episodes, 0, world_from_config(*size))
    (extractor,) = default_model().cached_features().values()
    seconds = {"generation": 0.0, "second_pass": 0.0, "alongside": 0.0}
    caches: dict[str, bytes] = {}
    for order in (("two_passes", "alongside"), ("alongside", "two_passes")):
        for way in order:
            with tempfile.TemporaryDirectory() as root:
                start = time.perf_counter()
                path = generate(spec, root, workers=2, progress=False,
                                extractors=[extractor] if way == "alongside" else ())
                generated = time.perf_counter()
                compute_features(path, extractor, progress=False)  # nothing left to do after "alongside"
                done = time.perf_counter()
                if way == "alongside":
                    seconds["alongside"] += done - start
                else:
                    seconds["generation"] += generated - start
                    seconds["second_pass"] += done - generated
                caches[way] = next((cache_directory(path, extractor) / DATA_DIR).glob("features*.memmap")).read_bytes()
    result = {"benchmark": "alongside", "size": f"{size[0]}x{size[1]}", "episodes": episodes, "rounds": 2,
              **{f"{k}_s": v / 2 for k, v in seconds.items()}}
    result["speedup"] = (seconds["generation"] + seconds["second_pass"]) / seconds["alongside"]
    result["alongside_over_generation_alone"] = seconds["alongside"] / seconds["generation"]
    result["same_bytes"] = caches["alongside"] == caches["two_passes"]
    return result


#: Profile buckets: (name, how to find its functions in cProfile's keys, own or cumulative time).
PROFILE_BUCKETS = (
    ("physics substeps", "<built-in method sapien.pysapien.step>", "own"),
    ("IK solves", "compute_inverse_kinematics", "own"),
    ("drive updates", "set_drive_target", "own"),
    ("rendering: submit", ("take_picture", "update_render"), "own"),
    ("rendering: waiting for the picture", "get_picture", "own"),
    ("readback (float RGBA -> uint8), pose check", ("tabletop.py:submit_picture", "tabletop.py:collect_picture"), "cum"),
    ("scene building (fresh world per episode)", ("tabletop.py:__init__", "tabletop.py:set_objects"), "cum"),
    ("writing to the memory-mapped split", "generate.py:_render", "cum"),
)


def bench_profile(size: tuple[int, int], episodes: int) -> dict:
    import cProfile
    import pstats

    from mmlang.data.conditions import TRAIN, Condition
    from mmlang.data.generate import generate
    from mmlang.data.storage import SplitSpec, world_from_config

    condition = Condition(name="bench", actions=["pushed left", "pushed right", "picked up", "put down"],
                          visible_objects=1, colours={o: ["red", "blue"] for o in ("banana", "cup", "football", "ring")})
    warm = SplitSpec(condition, TRAIN, 2, 1, world_from_config(*size))
    spec = SplitSpec(condition, TRAIN, episodes, 0, world_from_config(*size))
    with tempfile.TemporaryDirectory() as root:
        generate(warm, root, progress=False)  # shader compilation and mesh building, once per process
        profiler = cProfile.Profile()
        start = time.perf_counter()
        profiler.enable()
        path = generate(spec, root, progress=False)
        profiler.disable()
        seconds = time.perf_counter() - start
        from mmlang.data.storage import open_split
        frames = int(open_split(path)[LENGTH].sum())
    stats = pstats.Stats(profiler).stats  # {(file, line, name): (cc, ncalls, own, cumulative, callers)}

    def seconds_in(patterns: str | tuple[str, ...], which: str) -> float:
        patterns = (patterns,) if isinstance(patterns, str) else patterns
        total = 0.0
        for (file, _, name), (_, _, own, cumulative, _) in stats.items():
            label = f"{Path(file).name}:{name}" if file != "~" else name
            if any(p in label for p in patterns):
                total += own if which == "own" else cumulative
        return total

    raw = {name: seconds_in(patterns, which) for name, patterns, which in PROFILE_BUCKETS}
    # Nested buckets: rendering runs inside submit/collect_picture; recording (all the rest) inside _render().
    raw["readback (float RGBA -> uint8), pose check"] -= raw["rendering: submit"] + raw["rendering: waiting for the picture"]
    raw["writing to the memory-mapped split"] -= seconds_in("recording.py:record", "cum")
    episodes_seconds = seconds_in("generate.py:_render", "cum")
    raw["Python overhead (torchrl, controller, the rest)"] = episodes_seconds - sum(raw.values())
    result = {"benchmark": "profile", "size": f"{size[0]}x{size[1]}", "episodes": episodes, "frames": frames,
              "frames_per_s": frames / episodes_seconds, "ms_per_frame": 1e3 * episodes_seconds / frames,
              "card_s": seconds_in("card.py:write_card", "cum"), "split_s": seconds}
    result.update({f"ms/frame {name}": 1e3 * t / frames for name, t in raw.items()})
    return result


def bench_training(episodes: int, epochs: int = 10) -> dict:
    """Training frames/s of the conv encoder (on pixels) and of the default frozen backbone (on
    cached features), each in Lightning and in a plain loop over the same model and batches."""
    import lightning as L
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate
    from torch.nn import functional as F

    from mmlang.data.conditions import TRAIN, Condition
    from mmlang.data.datamodule import EpisodeDataset, collate_trimmed
    from mmlang.data.features import compute_features, with_features
    from mmlang.data.generate import generate
    from mmlang.data.storage import SplitSpec, load_split, world_from_config
    from mmlang.models import FusionNetwork
    from mmlang.models.curriculum import mask_words

    condition = Condition(name="bench", actions=["pushed left", "pushed right"], visible_objects=1,
                          colours={o: ["red", "blue"] for o in ("banana", "cup", "football", "ring")})
    spec = SplitSpec(condition, TRAIN, episodes, 0, world_from_config(128, 72))
    root = Path("data")
    path = generate(spec, root, progress=True)
    conf = str(Path(__file__).resolve().parents[1] / "conf")
    result = {"benchmark": "training", "episodes": episodes, "epochs": epochs}
    for vision in ("conv", "efficientnet_lite0"):
        with initialize_config_dir(conf, version_base="1.3"):
            model_cfg = compose("train", overrides=[f"model/encoders/vision={vision}"]).model

        def model() -> FusionNetwork:
            torch.manual_seed(0)
            return instantiate(model_cfg, _convert_="all", scheduler=None)

        extractors = model().cached_features()
        for extractor in extractors.values():
            compute_features(path, extractor)
        td = with_features(load_split(spec, root), path, extractors)
        dataset = EpisodeDataset(td, [*model().batch_keys, LENGTH])
        loader = torch.utils.data.DataLoader(dataset, batch_size=32, shuffle=False, collate_fn=collate_trimmed)
        n_frames = int(dataset.td[MASK].sum()) * epochs
        trainer = L.Trainer(max_epochs=epochs, accelerator="cpu", logger=False, enable_checkpointing=False,
                            enable_progress_bar=False, enable_model_summary=False, limit_val_batches=0)
        start = time.perf_counter()
        trainer.fit(model(), train_dataloaders=loader)
        lightning_fps = n_frames / (time.perf_counter() - start)

        plain = model()
        optimizer = torch.optim.Adam([p for p in plain.parameters() if p.requires_grad], lr=1e-3)
        plain.train()
        start = time.perf_counter()
        for _ in range(epochs):
            for batch in loader:
                slot_mask = plain.curriculum.draw(batch.shape[0], plain.device)
                logits = plain(batch, "teacher_forced", slot_mask)
                mask = batch[MASK]
                loss = F.cross_entropy(logits[mask], mask_words(batch[WORD], slot_mask)[mask])
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
        plain_fps = n_frames / (time.perf_counter() - start)
        result.update({f"{vision}_lightning_frames_per_s": lightning_fps, f"{vision}_plain_frames_per_s": plain_fps,
                       f"{vision}_ratio": lightning_fps / plain_fps})
    return result


def default_model() -> torch.nn.Module:
    """The default experiment's model, as ``train.py`` builds it (without its LR schedule)."""
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    with initialize_config_dir(str(Path(__file__).resolve().parents[1] / "conf"), version_base="1.3"):
        model_cfg = compose("train").model
    return instantiate(model_cfg, _convert_="all", scheduler=None)


def kernels_child(size: tuple[int, int], frames: int, steps: int) -> dict:
    """One kernel setting's measurement (``kernels``' child process): backbone frames/s and
    training steps/s of the default model, with digests of the features and trained weights."""
    import hashlib

    from tensordict import TensorDict

    from mmlang.keys import DISTRACTOR, INTERACTION, JOINTS
    from mmlang.kernels import record
    from mmlang.language import VOCABULARY

    torch.manual_seed(0)
    model = default_model()
    (key, extractor), = model.cached_features().items()
    generator = torch.Generator().manual_seed(0)
    pixels = torch.randint(0, 256, (frames, size[1], size[0], 3), dtype=torch.uint8, generator=generator)
    with torch.no_grad():
        extractor(pixels[:8])  # first-call set-up (oneDNN primitives) outside the timing
        start = time.perf_counter()
        features = torch.cat([extractor(chunk) for chunk in pixels.split(256)]).half()
        feature_seconds = time.perf_counter() - start
    batch_size, length = 32, 40
    batch = TensorDict({key: torch.randn(batch_size, length, extractor.feature_size, generator=generator),
                        JOINTS: torch.randn(batch_size, length, 6, generator=generator),
                        WORD: torch.randint(0, len(VOCABULARY), (batch_size, length), generator=generator),
                        MASK: torch.ones(batch_size, length, dtype=torch.bool),
                        INTERACTION: torch.randint(1, len(VOCABULARY), (batch_size, 3), generator=generator),
                        DISTRACTOR: torch.zeros(batch_size, 2, dtype=torch.int64),
                        LENGTH: torch.full((batch_size,), length)}, batch_size=[batch_size])
    optimizer = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=1e-3)
    model.train()
    start = time.perf_counter()
    for _ in range(steps):
        loss = model.training_step(batch, 0)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    train_seconds = time.perf_counter() - start
    weights = b"".join(p.detach().numpy().tobytes() for p in model.parameters() if p.requires_grad)
    return {"kernels": record(), "backbone_frames_per_s": frames / feature_seconds, "train_steps_per_s": steps / train_seconds,
            "features_digest": hashlib.blake2b(features.numpy().tobytes(), digest_size=8).hexdigest(),
            "weights_digest": hashlib.blake2b(weights, digest_size=8).hexdigest()}


def bench_kernels(size: tuple[int, int], episodes: int, steps: int) -> dict:
    """``kernels_child`` pinned, native and pinned on one thread, alternated over two rounds (so
    all see the same machine), each in a fresh process; ratios pinned/native."""
    import subprocess
    import sys

    from mmlang.kernels import OPT_OUT, PINNED

    base = {k: v for k, v in os.environ.items() if k not in PINNED and k != OPT_OUT}
    settings = {
        "pinned": base,
        "native": {**base, OPT_OUT: "1"},
        "pinned_1_thread": {**base, "OMP_NUM_THREADS": "1"},
    }
    runs: dict[str, list[dict]] = {name: [] for name in settings}
    for _ in range(2):
        for name, env in settings.items():
            done = subprocess.run([sys.executable, __file__, "kernels-child", "--size", f"{size[0]}x{size[1]}",
                                   "--episodes", str(episodes), "--epochs", str(steps)],
                                  env=env, capture_output=True, text=True, check=True)
            runs[name].append(json.loads(done.stdout.strip().splitlines()[-1]))
    result: dict = {"benchmark": "kernels", "size": f"{size[0]}x{size[1]}", "frames": episodes * 40, "steps": steps}
    for name, measured in runs.items():
        result[f"{name}_capability"] = measured[0]["kernels"]["aten_capability"]
        for metric in ("backbone_frames_per_s", "train_steps_per_s"):
            result[f"{name}_{metric}"] = sum(m[metric] for m in measured) / len(measured)
    for metric in ("backbone_frames_per_s", "train_steps_per_s"):
        result[f"pinned_over_native_{metric}"] = result[f"pinned_{metric}"] / result[f"native_{metric}"]
    for digest in ("features_digest", "weights_digest"):
        kind = digest.split("_")[0]
        result[f"same_{kind}_native"] = runs["pinned"][0][digest] == runs["native"][0][digest]
        result[f"same_{kind}_1_thread"] = runs["pinned"][0][digest] == runs["pinned_1_thread"][0][digest]
    return result


def _runtimes(read_out: ReadOutModule, example: torch.Tensor, threads: int, folder: Path) -> dict:
    """name -> (callable on a chunk of network input, set-up seconds): PyTorch eager,
    torch.compile, and the ONNX model in ONNX Runtime and OpenVINO (fp32, this many threads)."""
    try:
        import onnxruntime
        import openvino
    except ImportError as error:
        raise SystemExit(f"backbone: {error.name} is missing; install the benchmark extras: "
                         "pip install -e '.[bench]'") from error
    runtimes = {"eager": (read_out, 0.0)}
    import torch._inductor.config as inductor_config

    # A cold compile, timed as such; a cached one made under other kernels can crash here.
    inductor_config.force_disable_caches = True
    start = time.perf_counter()
    compiled = torch.compile(read_out, dynamic=False)
    compiled(example)
    runtimes["torch_compile"] = (compiled, time.perf_counter() - start)
    start = time.perf_counter()
    onnx_path = folder / "read_out.onnx"
    torch.onnx.export(read_out, (example,), str(onnx_path), input_names=["images"], output_names=["features"])
    export_seconds = time.perf_counter() - start
    start = time.perf_counter()
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads, options.inter_op_num_threads = threads, 1
    session = onnxruntime.InferenceSession(str(onnx_path), options, providers=["CPUExecutionProvider"])
    runtimes["onnxruntime"] = (lambda x: torch.from_numpy(session.run(None, {"images": x.numpy()})[0]),
                               export_seconds + time.perf_counter() - start)
    start = time.perf_counter()
    request = openvino.Core().compile_model(str(onnx_path), "CPU", {
        "INFERENCE_PRECISION_HINT": "f32", "INFERENCE_NUM_THREADS": threads, "PERFORMANCE_HINT": "LATENCY"})
    runtimes["openvino"] = (lambda x: torch.from_numpy(request(x.numpy())[0].copy()),
                            export_seconds + time.perf_counter() - start)
    return runtimes


def peak_flops(seconds: float = 2.0) -> float:
    """The cores' measured fp32 peak: FLOP/s of a 1024x1024 matrix product, repeated."""
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    a @ b
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        a @ b
        count += 1
    return 2 * 1024**3 * count / (time.perf_counter() - start)


def native_peak_flops() -> float:
    """``peak_flops`` with the CPU's native kernels (a fresh process with the pin's opt-out): the
    cores' own fp32 peak, the ceiling for any runtime whatever kernels it picks."""
    import subprocess
    import sys

    from mmlang.kernels import OPT_OUT, PINNED

    env = {**{k: v for k, v in os.environ.items() if k not in PINNED}, OPT_OUT: "1"}
    done = subprocess.run([sys.executable, __file__, "peak-child"], env=env, capture_output=True, text=True, check=True)
    return float(done.stdout.strip().splitlines()[-1])


def bench_backbone(size: tuple[int, int], episodes: int) -> dict:
    """The default frozen backbone's read-out (network + pooling, after the shared crop, normalising
    and resizing) in each runtime of ``_runtimes`` on the same frames, alternated over two rounds;
    frames/s, the ratio to eager, and how far each one's fp16 features are from eager's. The
    ceiling: the read-out's FLOPs per frame over ``native_peak_flops``."""
    import hashlib

    from torch.utils.flop_counter import FlopCounterMode

    from mmlang import kernels

    torch.manual_seed(0)
    (_, backbone), = default_model().cached_features().items()
    chunk = backbone.chunk_size
    frames = max(chunk, episodes * 40 // chunk * chunk)  # whole chunks: one compiled shape
    generator = torch.Generator().manual_seed(0)
    pixels = torch.randint(0, 256, (frames, size[1], size[0], 3), dtype=torch.uint8, generator=generator)
    start = time.perf_counter()
    chunks = [backbone.images(part) for part in pixels.split(chunk)]
    preprocess_fps = frames / (time.perf_counter() - start)
    read_out = ReadOutModule(backbone.read_out).eval()
    with FlopCounterMode(display=False) as counter:
        read_out(chunks[0])
    flops_per_frame = counter.get_total_flops() / chunk
    peak = native_peak_flops()
    threads = torch.get_num_threads()
    result: dict = {"benchmark": "backbone", "size": f"{size[0]}x{size[1]}", "frames": frames,
                    "network_input": "x".join(str(v) for v in chunks[0].shape[1:]),
                    "gflops_per_frame": flops_per_frame / 1e9, "native_peak_gflops": peak / 1e9,
                    "ceiling_frames_per_s": peak / flops_per_frame, "preprocess_frames_per_s": preprocess_fps}
    with tempfile.TemporaryDirectory() as folder, torch.no_grad():
        runtimes = _runtimes(read_out, chunks[0], threads, Path(folder))
        seconds = {name: 0.0 for name in runtimes}
        features = {}
        for _ in range(2):
            for name, (run, _setup) in runtimes.items():
                run(chunks[0])
                start = time.perf_counter()
                features[name] = torch.cat([run(part) for part in chunks]).half()
                seconds[name] += time.perf_counter() - start
    eager = features["eager"].float()
    for name, (_run, setup) in runtimes.items():
        fps = 2 * frames / seconds[name]
        difference = (features[name].float() - eager).abs()
        result.update({f"{name}_frames_per_s": fps, f"{name}_over_eager": fps * seconds["eager"] / (2 * frames),
                       f"{name}_of_ceiling": fps / result["ceiling_frames_per_s"], f"{name}_setup_s": setup,
                       f"{name}_max_abs_difference": difference.max().item(),
                       f"{name}_max_relative_difference": (difference.max() / eager.abs().max()).item(),
                       f"{name}_share_of_values_differing": (difference > 0).float().mean().item(),
                       f"{name}_features_digest": hashlib.blake2b(features[name].numpy().tobytes(), digest_size=8).hexdigest()})
    result["kernels"] = kernels.identity()
    return result


def bench_condition(experiment: str, scale: str) -> dict:
    """A condition's training and validation splits at ``scale``, generated as ``train.py``
    generates them with ``data.keep_pixels=false`` (the default model's frozen features cached as
    the episodes arrive; no pixels kept), one after the other, each in a fresh folder with its own
    pool of ``data.generation_workers`` processes (their start included, as in a run)."""
    from hydra import compose, initialize_config_dir

    from mmlang.data.generate import generate_splits
    from mmlang.data.pixels import restore_command
    from mmlang.data.storage import open_split
    from mmlang.training import build_data_for, build_model

    overrides = [f"experiment={experiment}", f"scale={scale}", "data.keep_pixels=false"]
    result: dict = {"benchmark": "condition", "experiment": experiment, "scale": scale}
    totals = {"episodes": 0, "frames": 0, "seconds": 0.0, "cpu_seconds": 0.0, "disk_bytes": 0}
    with tempfile.TemporaryDirectory() as root:
        with initialize_config_dir(str(Path(__file__).resolve().parents[1] / "conf"), version_base="1.3"):
            cfg = compose("train", overrides=[*overrides, f"paths.data_dir={root}"])
        datamodule = build_data_for(cfg, build_model(cfg))
        extractors = list(datamodule.features.values())
        world = datamodule.specs["train"].world
        result.update(size=f"{world.camera.width}x{world.camera.height}", workers=datamodule.generation_workers,
                      cores=os.cpu_count(), features=[e.fingerprint for e in extractors])
        for split in ("train", "val"):
            spec = datamodule.specs[split]
            start, cpu_start = time.perf_counter(), cpu_seconds()
            (path,) = generate_splits([spec], root, workers=datamodule.generation_workers, extractors=extractors,
                                      without_pixels=restore_command(overrides))
            measured = {"episodes": spec.n_episodes, "frames": int(open_split(path)[LENGTH].sum()),
                        "seconds": time.perf_counter() - start, "cpu_seconds": cpu_seconds() - cpu_start,
                        "disk_bytes": sum(f.stat().st_blocks * 512 for f in path.rglob("*") if f.is_file())}
            result.update({f"{split}_{k}": v for k, v in measured.items()})
            totals = {k: totals[k] + v for k, v in measured.items()}
        result["render_only_fps"] = render_only_fps(world)
    result.update(totals)
    result["episodes_per_s"] = totals["episodes"] / totals["seconds"]
    result["frames_per_s"] = totals["frames"] / totals["seconds"]
    result["ratio_to_ceiling"] = result["frames_per_s"] / result["render_only_fps"]
    result["cores_busy"] = totals["cpu_seconds"] / totals["seconds"]
    return result


#: The test tiers a developer runs (README): the fast tier of the edit loop and the full suite.
SUITE_TIERS = {"fast": ["-m", "not slow and not long"], "full": []}


def bench_suite(tier: str) -> dict:
    """Wall time of a test tier in a fresh pytest process, with its outcome counts."""
    import re
    import subprocess
    import sys

    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *SUITE_TIERS[tier]],
                          capture_output=True, text=True)
    seconds = time.perf_counter() - start
    summary = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else ""
    counts = {kind: int(n) for n, kind in re.findall(r"(\d+) (passed|failed|skipped|deselected|errors?)", summary)}
    return {"benchmark": "suite", "tier": tier, "seconds": seconds, "exit_code": done.returncode, **counts}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("benchmark", choices=("generation", "workers", "alongside", "training", "profile", "kernels", "kernels-child", "backbone", "peak-child",
                                                     "condition", "suite"))
    parser.add_argument("--size", type=parse_size, default=(398, 224))
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--epochs", type=int, default=10, help="training: epochs (Lightning's start-up is amortized over them)")
    parser.add_argument("--record", type=Path, help="also write the result with its provenance (commit, machine, day) "
                        "to this JSON file, e.g. docs/benchmarks/kernels.json, the file docs/performance.md quotes")
    parser.add_argument("--experiment", default="grid/v1_c6_o4_a4", help="condition: the experiment whose condition is made")
    parser.add_argument("--scale", default="large", help="condition: the scale (conf/scale/; large: the study's episode counts)")
    parser.add_argument("--tier", choices=tuple(SUITE_TIERS), default="fast", help="suite: which test tier")
    parser.add_argument("--load", default="nothing else running", help="what else ran on the machine, for the record")
    args = parser.parse_args()
    if args.benchmark == "generation":
        result = bench_generation(args.size, args.episodes)
    elif args.benchmark == "workers":
        result = bench_workers(args.size, args.episodes)
    elif args.benchmark == "alongside":
        result = bench_alongside(args.size, args.episodes)
    elif args.benchmark == "profile":
        result = bench_profile(args.size, args.episodes)
    elif args.benchmark == "kernels-child":
        print(json.dumps(kernels_child(args.size, args.episodes * 40, args.epochs)))
        return
    elif args.benchmark == "peak-child":
        print(peak_flops())
        return
    elif args.benchmark == "kernels":
        result = bench_kernels(args.size, args.episodes, args.epochs)
    elif args.benchmark == "backbone":
        result = bench_backbone(args.size, args.episodes)
    elif args.benchmark == "condition":
        result = bench_condition(args.experiment, args.scale)
    elif args.benchmark == "suite":
        result = bench_suite(args.tier)
    else:
        result = bench_training(args.episodes, args.epochs)
    result["threads"] = torch.get_num_threads()
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    with RESULTS.open("a") as f:
        f.write(json.dumps(result) + "\n")
    if args.record:
        from mmlang.files import write_json_atomic
        from mmlang.provenance import provenance

        write_json_atomic(args.record, {**result, "load": args.load, "provenance": provenance([])})
    print("| " + " | ".join(result) + " |")
    print("|" + "---|" * len(result))
    print("| " + " | ".join(f"{v:.3g}" if isinstance(v, float) else str(v) for v in result.values()) + " |")


if __name__ == "__main__":
    main()
