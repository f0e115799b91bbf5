"""A digest of every control period of three labelling grasps (the hand drive's state, the
servo targets, the clutch locks, the arm's state): two of a mug under the ``paper``
protocol, one of an eraser under ``touch_retry``, whose careful tries open the hand again
after clutches slipped. Run in this process with the compiled control kernels, or as
``python tests/_drive_trace.py`` with ``NUMBA_DISABLE_JIT=1`` to get the same code
interpreted."""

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

# (object, protocol, offsets from its settled centre [m]) of the grasps.
GRASPS = (
    ("mug", "paper", ((0.0, 0.0, 0.0), (0.0, -0.03, 0.02))),
    ("eraser", "touch_retry", ((0.0, 0.0, 0.0),)),
)


def trace() -> dict:
    """The digest of every period of the grasps, the periods in all, those with a slipped
    clutch and the clutches engaged again, the outcomes, and whether numba compiled."""
    import numba

    digest, outcomes = hashlib.sha256(), []
    count = {"periods": 0, "slipped": 0, "reengaged": 0}
    run = runner_module.ArmRunner._run

    def watched(self, duration, arm, close, spread, stop):
        def each():  # called every period after the check: record, then the grasp's stop
            d, h = self.data, self.hand
            for a in (d.qpos, d.qvel, d.ctrl, d.eq_active, h.state, self.model.eq_data):
                digest.update(np.ascontiguousarray(a).tobytes())
            broken = h.broken
            count["periods"] += 1
            count["slipped"] += any(broken)
            last = getattr(h, "trace_broken", broken)
            count["reengaged"] += sum(a and not b for a, b in zip(last, broken, strict=True))
            h.trace_broken = broken
            return stop is not None and stop()

        return run(self, duration, arm, close, spread, each)

    runner_module.ArmRunner._run = watched
    try:
        for name, protocol, offsets in GRASPS:
            settings = SceneSettings(with_robot=True)
            scene = build_scene(get_object(name), np.random.default_rng(3), settings)
            try:
                lab = GraspLab(scene, label_spec("physical", candidates=2, protocol=protocol))
                centre = scene.data.xpos[scene.object_body_id].copy()
                for k, offset in enumerate(offsets):
                    o = lab.grasp_point(centre + offset, candidate_rng(0, k))
                    outcomes.append([name, o.success, o.failure])
            finally:
                scene.close()
    finally:
        runner_module.ArmRunner._run = run
    return {
        "digest": digest.hexdigest(),
        **count,
        "outcomes": outcomes,
        "compiled": not numba.config.DISABLE_JIT,
    }


if __name__ == "__main__":
    import json

    print(json.dumps(trace()))
