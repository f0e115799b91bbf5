"""The WAM model: MuJoCo and Pinocchio agree, the scene steps cleanly, the servos track."""

from __future__ import annotations

import grasp_sim  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

# isort: split
import mujoco
import numpy as np
import pinocchio as pin
from _simple_object import SimpleObject

from grasp_sim.control.runner import hold, line, min_jerk, path_at, smooth
from grasp_sim.world import hand, layout
from grasp_sim.world.cameras import make_rig
from grasp_sim.world.robot import (
    HOME_QPOS,
    JOINT_LIMITS,
    PREFIX,
    TOOL_FRAME,
    WAM_XML,
    RobotHandles,
    build_robot,
    load_pinocchio,
)

FK_POS_TOL_M = 1e-6
FK_ROT_TOL_RAD = 1e-6
N_FK_CONFIGS = 100
TRACK_TOL_RAD = np.deg2rad(1.0)
STEP_SECONDS = 1.0


def test_build_robot_is_named_wam_and_attaches_with_prefix(robot_model):
    """build_robot() is the "wam" model; attached, its joints and tool site carry "wam/"."""
    assert build_robot().model == "wam"
    model = robot_model
    h = RobotHandles.from_model(model)
    assert model.joint(int(model.dof_jntid[h.dof[0]])).name == PREFIX + "j1"
    assert model.site(h.tool_site).name == PREFIX + "tool"
    assert len(h.arm_act) == 7 and len(h.hand_act) == 7


def test_tool_fk_mujoco_matches_pinocchio(robot_model):
    """The tool frame agrees between MuJoCo and Pinocchio over random joint vectors."""
    model = robot_model
    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    pmodel, pdata = load_pinocchio()
    fid = pmodel.getFrameId(TOOL_FRAME)
    rng = np.random.default_rng(0)
    for _ in range(N_FK_CONFIGS):
        q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
        data.qpos[h.qpos] = q
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(pmodel, pdata, q)
        T = pdata.oMf[fid]
        R_mj = data.site_xmat[h.tool_site].reshape(3, 3)
        assert np.linalg.norm(T.translation - data.site_xpos[h.tool_site]) < FK_POS_TOL_M
        assert np.linalg.norm(pin.log3(T.rotation.T @ R_mj)) < FK_ROT_TOL_RAD


def test_scene_steps_without_warning(robot_scene):
    """The robot scene with an object steps one second at home with no MuJoCo warning."""
    model, data = robot_scene(SimpleObject())
    mujoco.mj_step(model, data, nstep=int(STEP_SECONDS / model.opt.timestep))
    assert data.warning.number.sum() == 0
    assert np.all(np.isfinite(data.qpos))


def test_servos_track_a_joint_trajectory_within_1_deg_at_rest(robot_scene):
    """After a 1 s minimum-jerk move and 0.5 s of rest every arm joint is within 1 deg."""
    model, data = robot_scene()
    h = RobotHandles.from_model(model)
    goal = np.array([-0.3, 1.4, 0.6, 1.9, -1.4, -0.8, 1.0])
    n = int(1.0 / model.opt.timestep)
    for i in range(n):
        data.ctrl[h.arm_act] = min_jerk(HOME_QPOS, goal, (i + 1) / n)
        mujoco.mj_step(model, data)
    mujoco.mj_step(model, data, nstep=int(0.5 / model.opt.timestep))
    assert np.max(np.abs(data.qpos[h.qpos] - goal)) < TRACK_TOL_RAD


def test_paths_give_the_same_targets_at_many_phases_as_one_by_one():
    """A phase's targets evaluated in one array are those of one call a phase, bit for bit
    (the runner takes a whole phase's at once), and the closed forms hold."""
    rng = np.random.default_rng(5)
    qa, qb = rng.uniform(-2, 2, 7), rng.uniform(-2, 2, 7)
    phases = [(i + 1) / 37 - 0.25 / 37 for i in range(37)] + [0.0, 1.0, 1.2, -0.1]
    for path in (smooth(qa, qb), line(qa, qb), hold(qa), lambda s: qa * s):
        one_by_one = np.array([path(s) for s in phases])
        assert np.array_equal(path_at(path, phases), one_by_one)
    s = 0.3
    assert np.array_equal(smooth(qa, qb)(s), qa + (qb - qa) * (10 * s**3 - 15 * s**4 + 6 * s**5))
    assert np.array_equal(smooth(qa, qb)(1.2), smooth(qa, qb)(1.0))  # clipped to [0, 1]
    assert np.array_equal(smooth(qa, qb)(-0.1), qa) and np.allclose(smooth(qa, qb)(1.0), qb)
    assert np.array_equal(line(qa, qb)(s), qa + (qb - qa) * s)
    assert np.array_equal(hold(qa)(s), qa)


def test_home_pose_keeps_the_arm_out_of_the_stereo_view(robot_model):
    """At home no point of the arm's or hand's geoms projects into either stereo image."""
    model = robot_model
    data = mujoco.MjData(model)
    h = RobotHandles.from_model(model)
    data.qpos[h.qpos] = HOME_QPOS
    mujoco.mj_kinematics(model, data)
    rig = make_rig()
    robot_bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(PREFIX)]
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    pts = []
    for g in np.flatnonzero(np.isin(model.geom_bodyid, robot_bodies)):
        c, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        local = c + corners * half
        pts.append(local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g])
    pts = np.vstack(pts)
    for eye in ("left", "right"):
        uv, depth = rig.project(pts, eye)
        inside = (
            (depth > 0)
            & (uv[:, 0] >= 0)
            & (uv[:, 0] < layout.IMAGE_WIDTH)
            & (uv[:, 1] >= 0)
            & (uv[:, 1] < layout.IMAGE_HEIGHT)
        )
        assert not inside.any(), f"{inside.sum()} arm points in the {eye} image"


def test_asset_home_keyframe_is_home_qpos():
    """wam.xml's `home` keyframe is robot.HOME_QPOS with the hand open."""
    model = mujoco.MjModel.from_xml_path(str(WAM_XML))
    key = model.key("home")
    assert np.allclose(key.qpos[:7], HOME_QPOS) and np.allclose(key.qpos[7:], 0.0)


def test_arm_links_are_stopped_by_the_table(robot_scene):
    """A move that would sweep the forearm and wrist through the table top ends on it.

    The goal puts the forearm 18 cm into the table; the links' collision geoms (and the hand)
    must touch the table and stop there, within 5 mm, with no MuJoCo warning.
    """
    model, data = robot_scene()
    h = RobotHandles.from_model(model)
    table = model.geom("table").id
    goal = np.array([-0.12, 1.96, 0.0, 1.06, 0.24, 1.49, 0.0])
    n = int(1.5 / model.opt.timestep)
    touched, deepest = set(), 0.0
    for i in range(n + int(0.5 / model.opt.timestep)):
        data.ctrl[h.arm_act] = min_jerk(HOME_QPOS, goal, min(1.0, (i + 1) / n))
        mujoco.mj_step(model, data)
        for c in data.contact[: data.ncon]:
            if table in (c.geom1, c.geom2):
                other = c.geom2 if c.geom1 == table else c.geom1
                touched.add(model.body(model.geom_bodyid[other]).name)
                deepest = min(deepest, c.dist)
    assert any(name.startswith(f"{PREFIX}link") for name in touched), touched
    assert deepest > -0.005
    assert data.warning.number.sum() == 0


def _collides(model, a: int, b: int) -> bool:
    return bool(
        model.geom_contype[a] & model.geom_conaffinity[b]
        or model.geom_contype[b] & model.geom_conaffinity[a]
    )


def test_arm_links_never_collide_with_each_other_or_the_hand(robot_model):
    """Arm link geoms (contype 2 / conaffinity 1) pair with no robot geom; hand geoms pair
    with each other (finger-palm and finger-finger contacts)."""
    model = robot_model
    robot = [
        g for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name.startswith(PREFIX)
    ]
    colliding = [g for g in robot if model.geom_contype[g] or model.geom_conaffinity[g]]
    links = {model.body(model.geom_bodyid[g]).name for g in colliding}
    assert {f"{PREFIX}link{i}" for i in range(3, 8)} <= links
    hand_bodies = {PREFIX + b for b in hand.HAND_BODIES}
    in_hand = {g: model.body(model.geom_bodyid[g]).name in hand_bodies for g in colliding}
    for a in colliding:
        for b in colliding:
            assert _collides(model, a, b) == (in_hand[a] and in_hand[b])
