"""A minimal scene for the robot's own tests: table, WAM at the arm base, one free object.

Not the project's scene (grasp_sim/world/scene.py builds that); just enough world, from
the same layout constants, to test the arm, the hand and the grasp executor in isolation.
"""

from __future__ import annotations

import grasp_sim  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

# isort: split
from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control import mjcf

from grasp_sim.world import layout
from grasp_sim.world.robot import RobotHandles, build_robot, reset_to_home

OBJECT_BODY = "object"


@dataclass(frozen=True)
class SimpleObject:
    """A simple object: a cylinder (size = radius, half height) or a box (half sizes)."""

    kind: str = "cylinder"
    size: tuple[float, ...] = (0.03, 0.06)  # [m]
    mass: float = 0.3  # [kg]
    xy: tuple[float, float] = tuple(layout.WORKSPACE_CENTER[:2])  # [m]
    yaw: float = 0.0  # [rad]

    @property
    def half_height(self) -> float:
        return self.size[-1]


def _look_at_quat(pos: np.ndarray, target: np.ndarray) -> np.ndarray:
    """MuJoCo camera quaternion (w, x, y, z) looking from pos at target, image up ~ world z."""
    from scipy.spatial.transform import Rotation

    back = pos - target
    z = back / np.linalg.norm(back)  # MuJoCo cameras look along -z
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    q = Rotation.from_matrix(np.column_stack([x, y, z])).as_quat()
    return np.array([q[3], q[0], q[1], q[2]])


def build_scene_xml(obj: SimpleObject | None = None, with_robot: bool = True) -> mjcf.RootElement:
    """The scene as an MJCF tree (table, optional object, robot, stereo-left camera)."""
    root = mjcf.RootElement(model="robot_test")
    root.option.timestep = 0.002
    table_z = layout.TABLE_TOP_Z - layout.TABLE_THICKNESS / 2
    root.worldbody.add(
        "geom",
        name="table",
        type="box",
        size=[*layout.TABLE_HALF_SIZE, layout.TABLE_THICKNESS / 2],
        pos=[*layout.TABLE_CENTER_XY, table_z],
        friction=[0.8, 0.01, 0.0001],
    )
    root.worldbody.add("light", pos=[0.5, 0, 2.5], dir=[0, 0, -1])
    fovy = 2 * np.degrees(
        np.arctan(
            np.tan(np.radians(layout.HFOV_DEG) / 2) * layout.IMAGE_HEIGHT / layout.IMAGE_WIDTH
        )
    )
    root.worldbody.add(
        "camera",
        name="head",
        pos=layout.HEAD_POS,
        quat=_look_at_quat(layout.HEAD_POS, layout.HEAD_LOOK_AT),
        fovy=fovy,
    )
    if obj is not None:
        body = root.worldbody.add(
            "body",
            name=OBJECT_BODY,
            pos=[*obj.xy, layout.TABLE_TOP_Z + obj.half_height],
            euler=[0, 0, obj.yaw],
        )
        body.add("freejoint")
        body.add(
            "geom",
            type=obj.kind,
            size=obj.size,
            mass=obj.mass,
            friction=[0.8, 0.01, 0.0001],
            condim=4,
            rgba=[0.2, 0.5, 0.9, 1],
        )
    if with_robot:
        mount = root.worldbody.add(
            "site", name="arm_mount", pos=layout.ARM_BASE_POS, quat=layout.ARM_BASE_QUAT
        )
        mount.attach(build_robot())
    return root


def build_scene(
    obj: SimpleObject | None = None, with_robot: bool = True
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Compiles the scene and puts the robot at home."""
    xml = build_scene_xml(obj, with_robot)
    model = mujoco.MjModel.from_xml_string(xml.to_xml_string(), xml.get_assets())
    data = mujoco.MjData(model)
    if with_robot:
        reset_to_home(model, data)
    else:
        mujoco.mj_forward(model, data)
    return model, data


def hold_pose(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> None:
    """Teleports the arm to ``q`` (7,) at rest, servos holding there."""
    h = RobotHandles.from_model(model)
    data.qpos[h.qpos] = q
    data.qvel[h.dof] = 0.0
    data.ctrl[h.arm_act] = q
    mujoco.mj_forward(model, data)


def place_object(model: mujoco.MjModel, data: mujoco.MjData, pos: np.ndarray) -> None:
    """Puts the free object at ``pos`` (3,), upright and at rest."""
    joint = model.body(OBJECT_BODY).jntadr[0]
    adr, dof = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    data.qpos[adr : adr + 7] = [*pos, 1.0, 0.0, 0.0, 0.0]
    data.qvel[dof : dof + 6] = 0.0
    mujoco.mj_forward(model, data)
