"""The BarrettHand: holds a cylinder, closes on nothing without harm, and its TorqueSwitch."""

from __future__ import annotations

import grasp_sim  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

# isort: split
import mujoco
import numpy as np
import pytest
from _simple_object import OBJECT_BODY, SimpleObject

from grasp_sim.control.runner import ArmRunner, hold
from grasp_sim.planning.approach import ApproachSettings, grasp_poses
from grasp_sim.planning.ik import solve_ik
from grasp_sim.world import hand
from grasp_sim.world.robot import (
    HOME_QPOS,
    IDEAL_ARM,
    RobotHandles,
    apply_arm_dynamics,
    reset_to_home,
)

HOLD_MASS_KG = 0.5  # the pads hold a 0.5 kg object
HOLD_S = 2.0
HOLD_DRIFT_TOL_M = 0.01  # the held cylinder moves less than this in 2 s
CLOSE_S = 1.5  # the datasheet's 1 s open to closed, and time to settle
CLOSED_PROXIMAL_MIN_DEG = 138.0  # closing on nothing reaches the 140 deg stop
CLOSED_RATIO_TOL_DEG = 2.0  # ... with the distal at a third of it
PENETRATION_TOL_M = 1e-3  # hand parts closing on each other overlap less than this
JOINT_RANGE_SLACK_RAD = 0.02  # soft joint limits may be overrun this much
REST_SPEED_TOL = 0.05  # [rad/s] fingers at rest after closing
FREE_RATIO_TOL = 0.05
BLOCK_DEG = 50.0  # the obstacle stops F3's proximal link near here
BLOCK_TOL_DEG = 20.0  # the pad meets the post a little past the probe angle
DISTAL_PAST_MIN_RAD = 0.3  # a blocked proximal's distal winds on at least this far past 1/3
OPENING_TORQUE_NM = 2.0  # pushed open after breakaway, past the 1.2 N m drive cap ...
HOLD_TOL_DEG = 0.5  # ... the held proximal moves less than this
FINGER_SPEED_TOL = 0.15  # closing time within 15 % of the datasheet's 1.0 s
CYLINDER = SimpleObject(kind="cylinder", size=(0.03, 0.06), mass=HOLD_MASS_KG)
AIR_POINT = np.array([0.55, -0.08, 0.95])  # [m] a grasp point in free space above the table


def _runner(model, data, open_hand: bool = False):
    """The arm runner (its hand drive reads the fingers where they are); ``open_hand``
    first lays the fingers open flat (home has them tucked). The arm is the stiff ideal
    one: these tests are about the hand, not the wrist giving under its reactions."""
    apply_arm_dynamics(model, IDEAL_ARM)
    h = RobotHandles.from_model(model)
    if open_hand:
        data.qpos[h.hand_qpos] = 0.0
        mujoco.mj_forward(model, data)
    return h, ArmRunner(
        model, data, h, control_every=5, max_linear_speed=10.0, max_angular_speed=200.0
    )


def _hand_q(data, h) -> dict[str, float]:
    return dict(zip(hand.HAND_JOINTS, data.qpos[h.hand_qpos], strict=True))


def _close_on_cylinder_in_air(robot_scene, grip):
    """The arm still at a grasp pose in free space, a cylinder in front of the palm,
    gravity off, the fingers pre-shaped from flat and the hand closed on it.
    Returns (model, data, handles, runner, q, poses, gravity)."""
    poses = grasp_poses(AIR_POINT, ApproachSettings(grip=grip, drop_m=0.0))
    ik = solve_ik(poses.grasp)
    assert ik.converged
    near_surface = AIR_POINT + [0.0, CYLINDER.size[0], 0.0]
    model, data = robot_scene(CYLINDER, arm_q=ik.q, object_pos=near_surface)
    h, runner = _runner(model, data, open_hand=True)
    gravity = model.opt.gravity.copy()
    model.opt.gravity[:] = 0.0
    runner.run(0.3, hold(ik.q), 0.0, poses.spread)  # flat fingers turn in the palm plane
    runner.run(0.8, hold(ik.q), poses.preshape, poses.spread)
    runner.run(CLOSE_S, hold(ik.q), 1.0, poses.spread)
    return model, data, h, runner, ik.q, poses, gravity


@pytest.mark.parametrize("grip", ["power"])  # the pinch cages a 6 cm cylinder (approach.py)
def test_hand_holds_half_a_kilo_cylinder_against_gravity(robot_scene, grip):
    """A 0.5 kg cylinder closed on in free space stays put for 2 s once gravity acts."""
    model, data, h, runner, q, poses, gravity = _close_on_cylinder_in_air(robot_scene, grip)
    start = data.body(OBJECT_BODY).xpos.copy()
    model.opt.gravity[:] = gravity
    runner.run(HOLD_S, hold(q), 1.0, poses.spread)
    drift = np.linalg.norm(data.body(OBJECT_BODY).xpos - start)
    assert drift < HOLD_DRIFT_TOL_M
    assert hand.body_contacts(model, data, h.hand_bodies, model.body(OBJECT_BODY).id) > 0


def test_contact_counts_match_the_contact_list_per_hand_part(robot_scene):
    """The counter built once counts, for each finger, the palm and the whole hand, the
    contacts of the list with the object (the cylinder held: several parts touch it)."""
    model, data, h, *_ = _close_on_cylinder_in_air(robot_scene, "power")
    body = model.body(OBJECT_BODY).id
    parts = {f: [model.body(f"wam/{b}").id for b in hand.FINGER_BODIES[f]] for f in hand.FINGERS}
    parts |= {"palm": [h.hand_bodies[0]], "hand": list(h.hand_bodies)}
    counts = {}
    for name, bodies in parts.items():
        expected = sum(
            1
            for c in data.contact[: data.ncon]
            if {model.geom_bodyid[c.geom[0]], model.geom_bodyid[c.geom[1]]} & {body}
            and {model.geom_bodyid[c.geom[0]], model.geom_bodyid[c.geom[1]]} & set(bodies)
        )
        counts[name] = hand.BodyContacts(model, np.array(bodies), body)(data)
        assert counts[name] == expected == hand.body_contacts(model, data, bodies, body), name
    assert counts["hand"] >= 2 and sum(counts[f] > 0 for f in hand.FINGERS) >= 2


def _hand_penetration(model, data, h) -> float:
    """Deepest overlap between two hand geoms [m] (0 if none touch)."""
    bodies = set(h.hand_bodies.tolist())
    deepest = 0.0
    for c in data.contact[: data.ncon]:
        if {model.geom_bodyid[c.geom[0]], model.geom_bodyid[c.geom[1]]} <= bodies:
            deepest = max(deepest, -c.dist)
    return deepest


@pytest.mark.parametrize("spread", [0.0, np.pi / 2])
def test_hand_closes_on_nothing_without_penetration_or_warning(robot_scene, spread):
    """Closing fully on air ends at rest, inside the joint ranges, no hand part in another."""
    model, data = robot_scene()
    h, runner = _runner(model, data, open_hand=True)
    deepest = 0.0
    for _ in range(int(CLOSE_S / 0.05)):
        runner.run(0.05, hold(HOME_QPOS), 1.0, spread)  # raises on any MuJoCo warning
        deepest = max(deepest, _hand_penetration(model, data, h))
    q = data.qpos[h.hand_qpos]
    lo, hi = model.jnt_range[[model.joint(f"wam/{j}").id for j in hand.HAND_JOINTS]].T
    assert data.warning.number.sum() == 0
    assert deepest < PENETRATION_TOL_M
    assert np.all(q >= lo - JOINT_RANGE_SLACK_RAD) and np.all(q <= hi + JOINT_RANGE_SLACK_RAD)
    assert np.max(np.abs(data.qvel[h.hand_dof])) < REST_SPEED_TOL


def test_closing_on_nothing_reaches_the_stops_in_the_datasheet_time(robot_scene):
    """Spread 0: the fingers miss each other, reach 140 deg (distal 46.7) in about 1 s."""
    model, data = robot_scene()
    h, runner = _runner(model, data, open_hand=True)
    t_closed = None
    while data.time < CLOSE_S:
        runner.run(0.01, hold(HOME_QPOS), 1.0, 0.0)
        q = _hand_q(data, h)
        if t_closed is None and min(q[f + "_prox"] for f in hand.FINGERS) > np.radians(138):
            t_closed = data.time
    for f in hand.FINGERS:
        assert np.degrees(q[f + "_prox"]) > CLOSED_PROXIMAL_MIN_DEG
        assert abs(np.degrees(q[f + "_dist"] - q[f + "_prox"] / 3)) < CLOSED_RATIO_TOL_DEG
    assert t_closed is not None and abs(t_closed - 1.0) < FINGER_SPEED_TOL


def test_distal_follows_the_proximal_at_a_third_in_free_motion(robot_scene):
    """Half-way through closing on nothing every distal is at 1/3 of its proximal."""
    model, data = robot_scene()
    h, runner = _runner(model, data, open_hand=True)
    runner.run(0.4, hold(HOME_QPOS), 1.0, 0.0)  # proximals near 55 deg, still moving
    q = _hand_q(data, h)
    for f in hand.FINGERS:
        assert q[f + "_prox"] > np.deg2rad(20)
        assert abs(q[f + "_dist"] / q[f + "_prox"] - hand.DIST_RATIO) < FREE_RATIO_TOL


def _blocked_scene(robot_scene):
    """The robot at home with a fixed post in the way of F3's proximal link at BLOCK_DEG."""
    probe = robot_scene()[0]
    data = mujoco.MjData(probe)
    reset_to_home(probe, data)
    data.qpos[RobotHandles.from_model(probe).hand_qpos] = 0.0
    data.joint("wam/f3_prox").qpos = np.radians(BLOCK_DEG) + 0.05
    mujoco.mj_kinematics(probe, data)
    link = probe.body("wam/f3_prox_link").id
    R, p = data.xmat[link].reshape(3, 3), data.xpos[link]
    post = p + R @ [0.05, 0.0, 0.0095 + 0.012]  # 12 mm past the pad face, 5 cm out
    xml = robot_scene.xml()
    xml.worldbody.add("geom", name="post", type="sphere", size=[0.01], pos=post)
    model = mujoco.MjModel.from_xml_string(xml.to_xml_string(), xml.get_assets())
    data = mujoco.MjData(model)
    reset_to_home(model, data)
    return model, data


def test_torqueswitch_breaks_away_and_the_proximal_holds(robot_scene):
    """F3's proximal blocked: it stops, its distal winds on, and it holds when pushed open."""
    model, data = _blocked_scene(robot_scene)
    h, runner = _runner(model, data, open_hand=True)
    runner.run(CLOSE_S, hold(HOME_QPOS), 1.0, 0.0)
    q = _hand_q(data, h)
    assert runner.hand.broken[2]
    assert BLOCK_DEG <= np.degrees(q["f3_prox"]) < BLOCK_DEG + BLOCK_TOL_DEG
    assert q["f3_dist"] - q["f3_prox"] / 3 > DISTAL_PAST_MIN_RAD
    held = q["f3_prox"]
    dof = model.joint("wam/f3_prox").dofadr[0]
    data.qfrc_applied[dof] = -OPENING_TORQUE_NM  # negative: the opening direction
    runner.run(0.5, hold(HOME_QPOS), 1.0, 0.0)
    assert abs(np.degrees(data.joint("wam/f3_prox").qpos[0] - held)) < HOLD_TOL_DEG


def test_compiled_control_kernels_are_the_interpreted_code():
    """The compiled hand drive and speed watch (grasp_sim.control.kernels) give, period for
    period, bit for bit the states of the same code interpreted (numba off, in a second
    process): labelling grasps of a mug (one held with clutches slipping, one missed) and a
    touch_retry grasp of an eraser whose tries open the hand again (clutches re-engage).
    Each kernel is compiled for one signature only: the one compiled under the lock."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    from _drive_trace import trace

    from grasp_sim.control.hand_drive import control_kernels

    here = trace()
    script = Path(__file__).with_name("_drive_trace.py")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run(
        [sys.executable, str(script)], env=env, capture_output=True, text=True, check=True
    )
    there = json.loads(out.stdout.strip().splitlines()[-1])
    assert here["compiled"] and not there["compiled"]
    held, missed = [True, None], [False, "missed"]
    assert here["outcomes"] == [["mug", *held], ["mug", *missed], ["eraser", *held]]
    assert here["periods"] > 1000 and here["slipped"] > 100 and here["reengaged"] > 0
    assert {k: v for k, v in there.items() if k != "compiled"} == {
        k: v for k, v in here.items() if k != "compiled"
    }
    kernels = control_kernels()
    assert len(kernels.hand_update.signatures) == 1 and len(kernels.steady.signatures) == 1
