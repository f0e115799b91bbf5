"""``grasp-sim episode`` (one grasp trial) and ``grasp-sim bench episode``."""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from grasp_sim.cli import arguments

if TYPE_CHECKING:
    from grasp_sim.episode import EpisodeArtifacts, EpisodeSettings


def register(commands, bench) -> None:
    """Adds ``episode`` and ``bench episode``."""
    p = commands.add_parser(
        "episode",
        help="one grasp trial: render, classify, triangulate, IK, approach and close",
        description="Runs one grasp episode and prints its record. A failed grasp is a "
        "result (exit 0), recorded with its reason.",
    )
    p.add_argument("--object", required=True, help="built-in object name or mesh path (OBJ/STL)")
    p.add_argument(
        "--features",
        required=True,
        help="arm: a feature set (saxena, full, hyp1, hyp2, hyp12), a baseline (oracle, random,"
        " silhouette), a control (objectness), geometry (the stereo-geometry model of"
        " models/physical) or a predictor module:callable",
    )
    p.add_argument("--models", type=Path, metavar="DIR", help="use the model file DIR/<arm>.npz")
    p.add_argument(
        "--seed", type=arguments.seed, default=0, help="episode seed (pose, lighting, colours)"
    )
    p.add_argument("--json", action="store_true", help="print the record as one JSON object")
    p.add_argument(
        "--video",
        type=Path,
        help="write an mp4 (or .gif) from the overview camera "
        "and a still of the left image with the map and the chosen point",
    )
    p.add_argument("--grasp-region", help="how a mesh's grasp region is marked (top, all, z0:z1)")
    p.add_argument("--threshold", type=float, help="good-point probability (default 0.98)")
    p.add_argument(
        "--perception",
        default="bumblebee2",
        help="camera model preset: bumblebee2 (default) or ideal",
    )
    p.add_argument(
        "--protocol",
        help="how the grasp is made: paper (default: one approach, close, lift, hold) "
        "or touch_retry (touch-guided tries from above)",
    )
    p.add_argument(
        "--criterion",
        help="what counts as held: held (default: opposing contacts, survives a "
        "perturbation) or lift_only (5 cm up, touching the hand)",
    )
    p.add_argument(
        "--robot",
        default="wam",
        help="manipulator: wam (default), panda, or path/to/arm.urdf with arm.toml beside it"
        " (grasp-sim robots)",
    )
    _add_motion_arguments(p)
    p.set_defaults(func=_run_episode)

    b = bench.add_parser("episode", help="wall time of one episode per stage")
    b.add_argument("--object", default="box")
    b.add_argument("--features", default="hyp12")
    b.add_argument(
        "--models",
        type=Path,
        metavar="DIR",
        help="time the arm of the model file DIR/<features>.npz (geometry: models/physical)",
    )
    b.add_argument("--repeats", type=int, default=5, help="episodes (seeds 0..N-1)")
    b.add_argument(
        "--perception", default="bumblebee2", help="camera model preset: bumblebee2 or ideal"
    )
    b.add_argument(
        "--robot",
        action="append",
        help="manipulator (repeat to time several side by side: --robot wam --robot panda);"
        " default wam",
    )
    b.add_argument("--json", action="store_true")
    _add_motion_arguments(b)
    b.set_defaults(func=_run_bench)


def _add_motion_arguments(p) -> None:
    """The moving-object flags (grasp_sim.episode.motion_settings)."""
    p.add_argument("--motion", help="moving object: none (default), conveyor or turntable")
    p.add_argument(
        "--speed", type=float, help="conveyor speed [m/s] (default 0.05) or turntable rate [deg/s]"
    )
    p.add_argument("--heading", type=float, help="conveyor heading [deg] from +x towards +y")
    p.add_argument("--latency", help="perception latency: measured (default), paper or fixed")
    p.add_argument("--latency-s", type=float, help="the fixed latency [s]")
    p.add_argument("--strategy", help="open_loop (default), predictive or closed_loop")


def _motion(args):
    """The MotionSettings the flags name (the defaults for flags not given)."""
    from grasp_sim.episode.motion_settings import MotionSettings
    from grasp_sim.exceptions import ConfigError

    flags = {"--speed": args.speed, "--heading": args.heading, "--latency": args.latency}
    flags.update({"--latency-s": args.latency_s, "--strategy": args.strategy})
    stray = [flag for flag, value in flags.items() if value is not None]
    if args.motion in (None, "none") and stray:
        verb = "needs" if len(stray) == 1 else "need"
        raise ConfigError(f"{', '.join(stray)} {verb} --motion conveyor or --motion turntable")
    given = {
        "kind": args.motion,
        "latency": args.latency,
        "latency_s": args.latency_s,
        "strategy": args.strategy,
    }
    if args.speed is not None:
        given["speed_dps" if args.motion == "turntable" else "speed_mps"] = args.speed
    if args.heading is not None:
        given["heading_range_deg"] = (args.heading, args.heading)
    return MotionSettings(**{k: v for k, v in given.items() if v is not None})


def settings_from_args(args) -> EpisodeSettings:
    """The episode settings ``grasp-sim episode``'s arguments ask for.

    Raises:
        ConfigError, UnknownNameError: A bad threshold, camera preset, robot or motion.
    """
    import dataclasses

    from grasp_sim.episode import EpisodeSettings
    from grasp_sim.world.camera_model import get_camera_model

    get_camera_model(args.perception)  # a bad preset fails before the episode
    s = EpisodeSettings(
        grasp_region=args.grasp_region, perception=args.perception, robot=args.robot
    )
    if args.threshold is not None:
        if not 0.0 <= args.threshold <= 1.0:
            from grasp_sim.exceptions import ConfigError

            raise ConfigError(f"--threshold must be in [0, 1], got {args.threshold}")
        # An explicit threshold holds every map to it, a model file's own one included.
        s = dataclasses.replace(s, threshold=args.threshold, model_thresholds=False)
    s = dataclasses.replace(s, motion=_motion(args))
    return s.with_protocol(args.protocol, args.criterion)


def _run_episode(args: argparse.Namespace) -> int:
    from grasp_sim.episode import EpisodeArtifacts, models_in_dir, resolve_arm, run_episode
    from grasp_sim.jsonio import dumps_strict
    from grasp_sim.output_files import check_output_file

    models = {} if args.models is None else models_in_dir([args.features], args.models)
    settings = settings_from_args(args)
    size = (settings.scene.width, settings.scene.height)
    arm = resolve_arm(
        args.features, models.get(args.features), image_size=size, perception=settings.perception
    )
    if args.video:  # fail before the episode, not after it
        check_output_file(args.video, suffixes=(".mp4", ".gif"), flag="--video")
    artifacts = EpisodeArtifacts() if args.video else None
    rec = run_episode(
        args.object,
        arm.source(),
        args.seed,
        settings,
        artifacts=artifacts,
        video_every=20 if args.video else 0,
    )
    d = arm.annotate(rec.to_dict())
    if args.video:
        d.update(_write_media(args.video, artifacts))
    if args.json:
        print(dumps_strict(d))
    else:
        _print_record(d)
    return 0


def _write_media(video: Path, artifacts: EpisodeArtifacts) -> dict[str, str]:
    """Writes the still (left image, map, pick) and the video; returns their paths."""
    from grasp_sim import media

    written = {}
    still = video.with_name(video.stem + "_still.png")
    if artifacts.left is not None:
        media.write_png(
            still,
            media.overlay_map(artifacts.left, artifacts.prob, artifacts.good, artifacts.pixel),
        )
        written["still"] = str(still)
    if artifacts.frames:
        media.write_video(video, artifacts.frames, fps=25.0)
        written["video"] = str(video)
    return written


def _print_record(d: dict) -> None:
    """The record as a few human-readable lines."""
    outcome = "success" if d["success"] else f"failure: {d['failure']}"
    print(f"{d['object']} / {d.get('arm', d['features'])} / seed {d['seed']}: {outcome}")
    keys = ("grasp_pixel", "grasp_point_world", "grasp_point_error_m", "lift_m")
    moving = ("motion", "motion_speed", "latency_model", "latency_s", "strategy", "object_moved_m")
    for key in keys + tuple(k for k in moving if k in d):
        value = d[key]
        if isinstance(value, float):
            value = f"{value:.4f}"
        elif isinstance(value, list):
            value = (
                "[" + ", ".join(f"{x:.4f}" if isinstance(x, float) else str(x) for x in value) + "]"
            )
        print(f"  {key}: {value}")
    print("  timings: " + ", ".join(f"{k} {v:.3f}" for k, v in d["timings"].items()))
    for key in ("still", "video"):
        if key in d:
            print(f"  {key}: {d[key]}")


def _run_bench(args: argparse.Namespace) -> int:
    import os

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import cv2
    from tqdm import tqdm

    from grasp_sim.episode import (
        TIMING_KEYS,
        EpisodeSettings,
        check_source,
        models_in_dir,
        resolve_arm,
        run_episode,
    )
    from grasp_sim.jsonio import dumps_strict
    from grasp_sim.world.camera_model import get_camera_model

    cv2.setNumThreads(1)
    get_camera_model(args.perception)  # a bad preset fails before the episodes
    source = args.features
    if args.models is None:
        check_source(args.features)
    else:
        model = models_in_dir([args.features], args.models).get(args.features)
        source = resolve_arm(args.features, model, perception=args.perception).source()
    robots = args.robot or ["wam"]
    all_settings = [
        EpisodeSettings(perception=args.perception, motion=_motion(args), robot=r) for r in robots
    ]
    blocks = []
    for settings in all_settings:
        records = []
        # The first episode pays one-off costs (model load, GL context, calibration): warm up.
        run_episode(args.object, source, 10_000, settings)
        for seed in tqdm(range(args.repeats), desc=settings.robot, file=sys.stderr):
            records.append(run_episode(args.object, source, seed, settings).to_dict())
        medians = {k: statistics.median(r["timings"][k] for r in records) for k in TIMING_KEYS}
        successes = sum(r["success"] for r in records)
        blocks.append({"robot": settings.robot, "median_s": medians, "successes": successes})
    out = {
        "object": args.object,
        "features": args.features,
        "repeats": args.repeats,
        "perception": args.perception,
        "motion": settings.motion.kind,
        "threads": 1,
        **blocks[0],
    }
    if len(blocks) > 1:  # several robots: one block each, the first also at the top
        out["robots"] = blocks
    if args.json:
        print(dumps_strict(out))
        return 0
    for block in blocks:
        print(
            f"episode {args.object}/{args.features} ({args.perception}, {block['robot']}),"
            f" {args.repeats} runs, {block['successes']} successes, medians [s]:"
        )
        for k, v in block["median_s"].items():
            print(f"  {k:10s} {v:.3f}")
    return 0
