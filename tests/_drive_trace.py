"""A digest of every control period of two labelling grasps of a mug (the hand drive's state,
the servo targets, the clutch locks, the arm's state): run in this process with the compiled
control kernels, or as ``python tests/_drive_trace.py`` with ``NUMBA_DISABLE_JIT=1`` to get
the same code interpreted."""

from __future__ import annotations

import grasp_sim  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

# isort: split
import hashlib

import numpy as np

from grasp_sim.control import runner as runner_module
from grasp_sim.dataset.labels import label_spec
from grasp_sim.dataset.physical import GraspLab, candidate_rng
from grasp_sim.world.objects import get_object
from grasp_sim.world.scene import build_scene
from grasp_sim.world.scene_settings import SceneSettings

OFFSETS_M = ((0.0, 0.0, 0.0), (0.0, -0.03, 0.02))  # from the mug's settled centre [m]


def trace() -> dict:
    """The digest of every period of both grasps, the periods in all and those with a
    slipped clutch, the outcomes, and whether numba compiled the kernels."""
    import numba

    scene = build_scene(get_object("mug"), np.random.default_rng(3), SceneSettings(with_robot=True))
    lab = GraspLab(scene, label_spec("physical", candidates=2))
    digest, periods, slipped, outcomes = hashlib.sha256(), [0], [0], []
    run = runner_module.ArmRunner._run

    def watched(self, duration, arm, close, spread, stop):
        def each():  # called every period after the check: record, then the grasp's stop
            d, h = self.data, self.hand
            for a in (d.qpos, d.qvel, d.ctrl, d.eq_active, h.state, self.model.eq_data):
                digest.update(np.ascontiguousarray(a).tobytes())
            periods[0] += 1
            slipped[0] += any(h.broken)
            return stop is not None and stop()

        return run(self, duration, arm, close, spread, each)

    runner_module.ArmRunner._run = watched
    try:
        centre = scene.data.xpos[scene.object_body_id].copy()
        for k, offset in enumerate(OFFSETS_M):
            o = lab.grasp_point(centre + offset, candidate_rng(0, k))
            outcomes.append([o.success, o.failure])
    finally:
        runner_module.ArmRunner._run = run
        scene.close()
    return {
        "digest": digest.hexdigest(),
        "periods": periods[0],
        "slipped": slipped[0],
        "outcomes": outcomes,
        "compiled": not numba.config.DISABLE_JIT,
    }


if __name__ == "__main__":
    import json

    print(json.dumps(trace()))
