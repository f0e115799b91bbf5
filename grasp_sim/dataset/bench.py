"""``grasp-sim bench dataset --labels physical``: labelled candidates a second, and where
the time of one image goes (build, settle and render, the grasps, their physics steps)."""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace
from importlib.metadata import version

import numpy as np

from grasp_sim.dataset.generation import generate
from grasp_sim.dataset.labels import LabelSpec
from grasp_sim.dataset.plan import jobs, plan

BENCH_CLASSES = ("mug", "cereal_bowl", "stapler", "tea_cup")  # one image each, cycled
BENCH_SEED = 100
# The set the issue sized the target by: 1,000 images of 50 candidates each.
PROJECTED_IMAGES, PROJECTED_CANDIDATES = 1000, 50


def bench_physical(labels: LabelSpec, workers: int, images: int) -> dict:
    """Labels ``images`` synthetic images with ``workers`` processes (rounded up to as many of
    each bench class: fewer than four images take the first classes); the rates and, from
    one more image in this process, the split of an image's time. Every worker count labels
    the same images (those of one seed), so their rates compare.

    Returns:
        JSON-ready row: ``workers``, ``images``, ``candidates``, ``wall_s``,
        ``candidates_per_s`` (all of it, worker start-up included), ``steady_candidates_per_s``
        (after the first image finished), ``projected_1000x50_min`` (minutes a set of
        1,000 images of 50 candidates would take at the steady rate) and ``profile``
        (:func:`profile_image`).
    """
    classes = BENCH_CLASSES[: max(1, min(images, len(BENCH_CLASSES)))]
    per_class = -(-max(images, 1) // len(classes))
    stamps: list[float] = []
    with tempfile.TemporaryDirectory(prefix="grasp-sim-bench-") as tmp:
        t0 = time.perf_counter()
        ds = generate(
            tmp, per_class=per_class, classes=classes, seed=BENCH_SEED,
            workers=workers, labels=labels, progress=lambda done, total: stamps.append(
                time.perf_counter()),
        )  # fmt: skip
        wall = time.perf_counter() - t0
        counts = [int(row["candidates"]) for row in ds.entries]
    n = sum(counts)
    steady = float("nan")
    if len(stamps) > 2:  # stamps[0] is the start call
        steady = sum(counts[1:]) / (stamps[-1] - stamps[1])
    return {
        "workers": workers,
        "images": len(counts),
        "candidates": n,
        "wall_s": round(wall, 2),
        "candidates_per_s": round(n / wall, 2),
        "steady_candidates_per_s": round(steady, 2),
        "projected_1000x50_min": round(PROJECTED_IMAGES * PROJECTED_CANDIDATES / steady / 60, 1)
        if steady > 0
        else None,
        "profile": profile_image(labels),
    }


def profile_image(labels: LabelSpec, seed: int = BENCH_SEED) -> dict:
    """Times the stages of labelling one mug image in this process [s] and the grasps'
    physics (simulated seconds and MuJoCo steps a grasp, steps a wall second); the control
    kernels are loaded first (once a process, not a grasp's time)."""
    from grasp_sim.control.hand_drive import control_kernels
    from grasp_sim.dataset.physical import GraspLab, candidate_rng, image_candidates
    from grasp_sim.dataset.render import LeftView, scene_settings
    from grasp_sim.perception.camera_chain import scene_settings_for
    from grasp_sim.world.objects import get_object
    from grasp_sim.world.scene import build_scene

    control_kernels()
    spec = replace(plan("synthetic", per_class=1, classes=["mug"], seed=seed), labels=labels)
    rng = np.random.default_rng(jobs(spec)[0].seed)
    t = [time.perf_counter()]
    scene = build_scene(
        get_object("mug"), rng, scene_settings_for(scene_settings(spec), spec.perception)
    )
    t.append(time.perf_counter())
    lab = GraspLab(scene, labels)
    t.append(time.perf_counter())
    view = LeftView(scene, spec.perception)
    _, whole = view.masks()
    view.rgb(rng)
    depth, rig = view.depth_and_rig()
    view.close()
    t.append(time.perf_counter())
    pixels = image_candidates(whole, labels, rng, rig)
    sim_s, grasp_s = [], []
    for k, (u, v) in enumerate(pixels):
        g0 = time.perf_counter()
        lab.grasp_pixel(rig, depth, (int(u), int(v)), candidate_rng(0, k))
        grasp_s.append(time.perf_counter() - g0)
        sim_s.append(scene.data.time - lab.saved.time)
    scene.close()
    step = scene.model.opt.timestep
    return {
        "build_s": round(t[1] - t[0], 3),
        "settle_s": round(t[2] - t[1], 3),
        "render_s": round(t[3] - t[2], 3),
        "grasps": len(pixels),
        "grasp_s_mean": round(float(np.mean(grasp_s)), 3),
        "grasp_sim_s_mean": round(float(np.mean(sim_s)), 3),
        "grasp_steps_mean": round(float(np.mean(sim_s)) / step, 1),
        "steps_per_wall_s": round(float(np.sum(sim_s) / step / np.sum(grasp_s)), 0),
        "mujoco": version("mujoco"),
    }


def format_row(row: dict) -> str:
    """One line of the benchmark's text output."""
    p = row["profile"]
    return (
        f"workers {row['workers']}: {row['candidates']} labelled candidates on {row['images']}"
        f" images in {row['wall_s']} s = {row['candidates_per_s']}/s"
        f" ({row['steady_candidates_per_s']}/s after the first image: 1,000 images of 50"
        f" in {row['projected_1000x50_min']} min); one image: build"
        f" {p['build_s']} s, settle {p['settle_s']} s, render {p['render_s']} s, a grasp"
        f" {p['grasp_s_mean']} s ({p['grasp_steps_mean']:.0f} physics steps,"
        f" {p['steps_per_wall_s']:.0f} steps/s)"
    )
