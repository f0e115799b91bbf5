"""Small trial functions for testing the experiment runner's own machinery.

Worker processes import this module by name (the tests folder is on their path), so each
function here stands for a kind of trial: one that returns a record, raises, hangs or kills
its worker. The object name picks the behaviour of :func:`misbehave`.
"""

from __future__ import annotations

import os
import signal
import time

STAGES = ("render_s", "classify_s", "stereo_s", "ik_s", "sim_s", "total_s")


def record(trial: dict) -> dict:
    """A well-formed episode record whose outcome is a function of the seed alone."""
    success = trial["seed"] % 3 != 0
    return {
        "object": trial["object"],
        "features": trial["features"],
        "seed": trial["seed"],
        "success": success,
        "failure": None if success else "missed",
        "grasp_pixel": [trial["seed"] % 640, trial["seed"] % 480],
        "grasp_point_world": [0.1, 0.2, 0.3],
        "grasp_point_error_m": 0.004,
        "lift_m": 0.1 if success else 0.0,
        "timings": dict.fromkeys(STAGES, 0.001),
    }


def slow(trial: dict) -> dict:
    """A record after a pause of ``settings["sleep_s"]`` seconds (default 0.2)."""
    time.sleep(trial["settings"].get("sleep_s", 0.2))
    return record(trial)


def misbehave(trial: dict) -> dict:
    """Raises for object "raise", hangs for "hang", kills its worker for "die"."""
    obj = trial["object"]
    if obj == "raise":
        raise ValueError("trial refused on purpose")
    if obj == "hang":
        time.sleep(3600)
    if obj == "die":
        os.kill(os.getpid(), signal.SIGKILL)
    return record(trial)
