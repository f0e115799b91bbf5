"""One grasp in MuJoCo: plan (IK), move, approach, close, lift, hold, and judge it.

The executor needs only the compiled model and data of a scene that holds the WAM (names
prefixed as :class:`~grasp_sim.world.robot.RobotNames` says) and a free object body; it
does not know the Scene class. The arm tracks minimum-jerk joint trajectories through its
position servos (gravity is compensated by the bodies' ``gravcomp``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from grasp_sim.planning.approach import DEFAULT_APPROACH, ApproachSettings, grasp_poses
from grasp_sim.planning.ik import DEFAULT_IK, IKSettings, solve_ik
from grasp_sim.world import hand, layout
from grasp_sim.world.robot import HOME_QPOS, RobotHandles, RobotNames

FAILURES = ("ik_unreachable", "missed", "dropped", "sim_unstable")


@dataclass(frozen=True)
class GraspSettings:
    """Timing and thresholds of :func:`execute_grasp` (times are simulated seconds).

    Attributes:
        move_s: Home (or wherever the arm is) to the pre-grasp.
        approach_s: Straight approach from the pre-grasp to the grasp pose.
        approach_waypoints: IK points along the straight approach.
        close_s: Time given to the fingers to close fully.
        lift_m: Height the hand rises after closing [m] (at least 0.10 by the task).
        lift_s: Duration of the lift.
        hold_s: Hold at the top before judging.
        success_height_m: The object's lowest point must end this far above the table [m].
        control_every: Physics steps per control update (servo targets are set between).
        max_linear_speed: A free or sliding body faster than this [m/s] counts as
            ``sim_unstable`` (nothing in a table-top grasp moves at 10 m/s; an object
            shot out of a deep contact does).
        max_angular_speed: Likewise for any rotational speed [rad/s].
        joint_noise_rad: Standard deviation of Gaussian noise on the commanded joint
            targets [rad], drawn from the caller's rng (0 = exact).
        ik: IK solver settings.
        approach: Grasp pose offsets.
    """

    move_s: float = 1.0
    approach_s: float = 0.5
    approach_waypoints: int = 4
    close_s: float = 0.6
    lift_m: float = 0.12
    lift_s: float = 0.6
    hold_s: float = 2.0
    success_height_m: float = 0.05
    control_every: int = 5
    max_linear_speed: float = 10.0
    max_angular_speed: float = 200.0
    joint_noise_rad: float = 0.0
    ik: IKSettings = DEFAULT_IK
    approach: ApproachSettings = DEFAULT_APPROACH


DEFAULT_GRASP = GraspSettings()


@dataclass(frozen=True)
class GraspResult:
    """Outcome of :func:`execute_grasp`.

    Attributes:
        success: The object's lowest point ends at least ``success_height_m`` above the
            table top and the object touches the hand.
        failure: None on success, else one of :data:`FAILURES` (see execute_grasp).
        lift_m: Rise of the object's lowest point from the start to the end [m].
        touching: Object and hand in contact at the end.
        ik_pos_err_m: Largest tool position error of the IK solutions used [m] (of the
            failing one for ``ik_unreachable``).
        sim_s: Wall time spent, IK and simulation together [s].
        sim_time_s: Simulated time [s].
        frames: Number of times the frame callback was called.
        q_grasp: (7,) joint angles of the grasp pose (empty if IK failed).
    """

    success: bool
    failure: str | None
    lift_m: float
    touching: bool
    ik_pos_err_m: float
    sim_s: float
    sim_time_s: float = 0.0
    frames: int = 0
    q_grasp: np.ndarray = field(default_factory=lambda: np.zeros(0))


def min_jerk(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Minimum-jerk interpolation between q0 and q1 at phase s in [0, 1]."""
    s = float(np.clip(s, 0.0, 1.0))
    return q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def lowest_z(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> float:
    """World height of the lowest point of a body's collision geoms [m].

    Mesh geoms use their vertices, primitives the corners of their bounding box (exact
    for upright boxes and cylinders, slightly low for tilted ones).
    """
    z = np.inf
    for g in np.flatnonzero(model.geom_bodyid == body):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue
        R = data.geom_xmat[g].reshape(3, 3)
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            m = model.geom_dataid[g]
            a, n = model.mesh_vertadr[m], model.mesh_vertnum[m]
            pts = model.mesh_vert[a : a + n]
        else:
            c, h = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            pts = c + signs * h
        z = min(z, float(np.min(pts @ R[2] + data.geom_xpos[g, 2])))
    return z


class _Unstable(Exception):
    """The simulation blew up (warning, NaN or runaway speed)."""


class _Runner:
    """Steps the scene with arm and hand targets, watching for instability."""

    def __init__(self, model, data, h, settings, rng, on_frame, frame_every):
        self.model, self.data, self.h, self.s = model, data, h, settings
        self.rng, self.on_frame, self.frame_every = rng, on_frame, frame_every
        self.dt = model.opt.timestep * settings.control_every
        self.warnings0 = data.warning.number.copy()
        # Velocity feed-forward: a position servo kp (q* - q) - kv qdot lags a moving target
        # by kv/kp * qdot*; commanding q* + kv/kp * qdot* turns it into a PD tracker.
        kp = model.actuator_gainprm[h.arm_act, 0]
        kv = -model.actuator_biasprm[h.arm_act, 2]
        self.lead = kv / kp
        self.linear = np.zeros(model.nv, dtype=bool)
        for j in range(model.njnt):
            adr = model.jnt_dofadr[j]
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                self.linear[adr : adr + 3] = True
            elif model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE:
                self.linear[adr] = True
        self.frames = 0
        self.steps = 0

    def run(
        self, duration: float, arm: Callable[[float], np.ndarray], close, spread: float
    ) -> None:
        """Runs ``duration`` seconds; arm(s) gives the arm target at phase s in [0, 1]."""
        n = max(1, int(round(duration / self.dt)))
        d = self.data
        d.ctrl[self.h.hand_act] = hand.hand_ctrl(close, spread)
        for i in range(n):
            s = (i + 1) / n
            qd = (arm(min(1.0, s + 0.5 / n)) - arm(s - 0.5 / n)) * n / duration
            q = arm(s) + self.lead * qd
            if self.s.joint_noise_rad > 0:
                q = q + self.rng.normal(0.0, self.s.joint_noise_rad, q.shape)
            d.ctrl[self.h.arm_act] = q
            mujoco.mj_step(self.model, d, nstep=self.s.control_every)
            self.steps += self.s.control_every
            self._check()
            if self.on_frame is not None and self.steps % self.frame_every < self.s.control_every:
                self.on_frame(d)
                self.frames += 1

    def _check(self) -> None:
        d = self.data
        if np.any(d.warning.number != self.warnings0):
            raise _Unstable("MuJoCo warning")
        speed = np.abs(d.qvel)
        if not np.all(np.isfinite(speed)):
            raise _Unstable("NaN")
        if np.any(speed[self.linear] > self.s.max_linear_speed) or np.any(
            speed[~self.linear] > self.s.max_angular_speed
        ):
            raise _Unstable("runaway speed")


def _resolve_body(model: mujoco.MjModel, body: int | str) -> int:
    return model.body(body).id if isinstance(body, str) else int(body)


@dataclass(frozen=True)
class GraspPlan:
    """Joint waypoints of a grasp: pre-grasp, straight approach (ending at the grasp), lift.

    Attributes:
        waypoints: (7,) joint vectors [rad]; empty where IK failed.
        spread: F1/F2 spread to hold throughout [rad].
        preshape: (3,) finger closure (0..1) held during the move and the approach.
        ik_pos_err_m: Largest IK position error among the solves [m].
        reachable: Every solve converged.
    """

    waypoints: tuple[np.ndarray, ...]
    spread: float
    preshape: tuple[float, float, float]
    ik_pos_err_m: float
    reachable: bool


def plan_grasp(target_world: np.ndarray, settings: GraspSettings = DEFAULT_GRASP) -> GraspPlan:
    """IK for the pre-grasp, the points of the straight approach, and the lift."""
    poses = grasp_poses(target_world, settings.approach)
    targets = []
    for k in range(settings.approach_waypoints + 1):
        T = poses.pregrasp.copy()
        T[:3, 3] += (poses.grasp[:3, 3] - poses.pregrasp[:3, 3]) * k / settings.approach_waypoints
        targets.append(T)
    lift = poses.grasp.copy()
    lift[:3, 3] += [0.0, 0.0, settings.lift_m]
    targets.append(lift)
    # Seed from home, the pose the arm starts in (and the grasp family it was chosen next
    # to); each later point from the previous solution, so the path stays on one branch.
    q, worst, waypoints = HOME_QPOS, 0.0, []
    for T in targets:
        r = solve_ik(T, q, settings.ik)
        worst = max(worst, r.pos_err_m)
        if not r.converged:
            return GraspPlan((), poses.spread, poses.preshape, worst, False)
        q = r.q
        waypoints.append(q)
    return GraspPlan(tuple(waypoints), poses.spread, poses.preshape, worst, True)


def execute_grasp(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    target_world: np.ndarray,
    *,
    object_body: int | str,
    settings: GraspSettings = DEFAULT_GRASP,
    rng: np.random.Generator,
    names: RobotNames | None = None,
    on_frame: Callable[[mujoco.MjData], None] | None = None,
    frame_every: int = 20,
) -> GraspResult:
    """Grasps the object at ``target_world`` with an approach from the right and judges it.

    Sequence: IK (pre-grasp 10 cm to the right, straight approach, grasp, lift); a
    minimum-jerk joint move from the current pose to the pre-grasp; the straight approach
    with the hand open; the hand closes fully; the hand rises ``lift_m``; a hold of
    ``hold_s``. The object's state is judged at the end of the lift and of the hold.

    Failure codes:
        ``ik_unreachable``: IK did not converge (within its tolerances) for one of the
            pre-grasp, approach, grasp or lift poses; nothing was simulated.
        ``missed``: at the end of the lift the object is not held (its lowest point is
            below the success height, or it does not touch the hand): the hand closed
            without holding it, or knocked it away.
        ``dropped``: held at the end of the lift, but not at the end of the hold (it
            slipped out or fell during the hold).
        ``sim_unstable``: a MuJoCo warning was raised, or a NaN or a joint speed above
            ``max_linear_speed`` / ``max_angular_speed`` appeared; the run stops there.

    Args:
        model, data: A compiled scene with the robot (data is advanced in place).
        target_world: (3,) grasp point [m] in the world.
        object_body: The object's body (name or id).
        settings: Timing, thresholds, IK and approach settings.
        rng: Source of the optional command noise.
        names: Robot names in the model (default prefix ``"wam/"``).
        on_frame: Called with ``data`` every ``frame_every`` physics steps (for videos).
        frame_every: Physics steps between frame callbacks.

    Returns:
        GraspResult.
    """
    t0 = time.perf_counter()
    h = RobotHandles.from_model(model, names)
    body = _resolve_body(model, object_body)
    q_start = data.qpos[h.qpos].copy()
    plan = plan_grasp(target_world, settings)
    ik_err, ok, waypoints = plan.ik_pos_err_m, plan.reachable, plan.waypoints

    def result(failure: str | None, touching: bool, lift: float, sim_time: float, frames: int):
        return GraspResult(
            success=failure is None,
            failure=failure,
            lift_m=lift,
            touching=touching,
            ik_pos_err_m=ik_err,
            sim_s=time.perf_counter() - t0,
            sim_time_s=sim_time,
            frames=frames,
            q_grasp=waypoints[-2] if ok else np.zeros(0),
        )

    if not ok:
        return result("ik_unreachable", False, 0.0, 0.0, 0)

    z0 = lowest_z(model, data, body)
    table = layout.TABLE_TOP_Z
    sim0 = data.time
    runner = _Runner(model, data, h, settings, rng, on_frame, frame_every)

    def held() -> tuple[bool, bool]:
        touching = hand.body_contacts(model, data, h.hand_bodies, body) > 0
        high = lowest_z(model, data, body) - table >= settings.success_height_m
        return touching and high, touching

    def segment(qa: np.ndarray, qb: np.ndarray) -> Callable[[float], np.ndarray]:
        return lambda s: min_jerk(qa, qb, s)

    pre, *approach, lift_q = waypoints
    grasp_q = approach[-1]
    try:
        runner.run(settings.move_s, segment(q_start, pre), close=plan.preshape, spread=plan.spread)
        per = settings.approach_s / len(approach)
        qa = pre
        for qb in approach:
            # Linear in joint space between close IK points: a straight line in space.
            line = lambda s, qa=qa, qb=qb: qa + (qb - qa) * s  # noqa: E731
            runner.run(per, line, close=plan.preshape, spread=plan.spread)
            qa = qb
        runner.run(settings.close_s, lambda s: grasp_q, close=1.0, spread=plan.spread)
        runner.run(settings.lift_s, segment(grasp_q, lift_q), close=1.0, spread=plan.spread)
        lifted, _ = held()
        runner.run(settings.hold_s, lambda s: lift_q, close=1.0, spread=plan.spread)
    except _Unstable:
        return result("sim_unstable", False, 0.0, data.time - sim0, runner.frames)
    ok_end, touching = held()
    lift = lowest_z(model, data, body) - z0
    failure = None if ok_end else ("dropped" if lifted else "missed")
    return result(failure, touching, lift, data.time - sim0, runner.frames)
