"""A seeded scene: table, one object in a random pose, lighting, the stereo head, optionally
the WAM, composed with ``dm_control.mjcf`` and compiled once.

Contacts: the object rests on an invisible collision plane at the table top (plane-convex
contacts give several points, so flat-bottomed objects stand still; one-point box-mesh
contacts rock). Bitmasks keep the arm out of that plane and the object out of the table
box:

==============  =======  ===========  =========================================
geom            contype  conaffinity  touches
==============  =======  ===========  =========================================
robot (R's)        2         1        table box, object
table box          1         2        robot
table plane        0         4        object
object hulls       4         2        robot, table plane
==============  =======  ===========  =========================================
(x touches y when x.contype & y.conaffinity or y.contype & x.conaffinity.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import trimesh

import grasp_sim  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from grasp_sim.world import cameras, layout
from grasp_sim.world.objects import ObjectSpec, mass_properties, surface_points, visual_pieces

OBJECT_BODY = "object"
VISUAL_GROUP, COLLISION_GROUP = 2, 3  # Menagerie's convention
OBJECT_FRICTION = (1.0, 0.005, 0.0001)  # sliding, torsional, rolling
PLACE_GAP_M = 0.0002  # start just above the table so the first step has no deep contact
OVERVIEW_FOVY_DEG = 60.0
# (contype, conaffinity) bits, see the table above; the robot's geoms are (2, 1).
OBJECT_BITS, TABLE_BITS, PLANE_BITS = (4, 2), (1, 2), (0, 4)


@dataclass(frozen=True)
class SceneSettings:
    """How a scene is built. Variants through ``dataclasses.replace``.

    Attributes:
        with_robot: Attach the WAM + BarrettHand (``grasp_sim.world.robot.build_robot``).
        width, height: Stereo image size [px]; the field of view stays 66 deg.
        workspace_half_extent: Object x/y offset range [m] around layout.WORKSPACE_CENTER.
        yaw_range_deg: Object yaw range [deg], uniform.
        randomize_lighting: Draw light directions and intensities from the rng.
        randomize_colors: Draw object and table colours from the rng (else fixed defaults).
        camera_jitter_m: Head position jitter [m] per axis (both eyes move together).
        camera_jitter_deg: Head rotation jitter [deg].
        shadows: Shadow-casting lights (about 8x slower renders on CPU).
        timestep: Physics step [s].
    """

    with_robot: bool = False
    width: int = layout.IMAGE_WIDTH
    height: int = layout.IMAGE_HEIGHT
    workspace_half_extent: tuple[float, float] = tuple(layout.WORKSPACE_HALF_EXTENT)
    yaw_range_deg: tuple[float, float] = (-180.0, 180.0)
    randomize_lighting: bool = True
    randomize_colors: bool = True
    camera_jitter_m: float = 0.0
    camera_jitter_deg: float = 0.0
    shadows: bool = False
    timestep: float = 0.002


@dataclass
class Scene:
    """A compiled scene and its renderer. Build with ``build_scene``.

    Attributes:
        model, data: MuJoCo model and state.
        rig: The stereo head (K, baseline, poses).
        settings: What it was built with.
        spec: The object.
        object_name: ``spec.name``.
        object_body: Name of the object's body ("object").
        object_body_id: Its body id.
        grasp_geom_ids: Visual geom ids (K,) of the grasp region.
        object_geom_ids: Visual geom ids of the whole object.
        mjcf_root: The composed dm_control MJCF (for inspection or re-use).
    """

    model: object
    data: object
    rig: cameras.StereoRig
    settings: SceneSettings
    spec: ObjectSpec
    object_body_id: int
    grasp_geom_ids: np.ndarray
    object_geom_ids: np.ndarray
    mjcf_root: object = None
    object_body: str = OBJECT_BODY
    _renderer: object = field(default=None, repr=False)

    @property
    def object_name(self) -> str:
        return self.spec.name

    # --- physics -------------------------------------------------------------------------
    def settle(self, seconds: float) -> None:
        """Steps physics for ``seconds`` so the object comes to rest."""
        import mujoco

        mujoco.mj_step(self.model, self.data, nstep=max(1, round(seconds / self.model.opt.timestep)))

    def object_pose(self) -> np.ndarray:
        """T_world_object (4, 4) of the object frame (its lowest point at the origin)."""
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[self.object_body_id].reshape(3, 3)
        T[:3, 3] = self.data.xpos[self.object_body_id]
        return T

    def object_lowest_z(self) -> float:
        """Lowest world z [m] of the object's collision geometry."""
        m, d = self.model, self.data
        lowest = math.inf
        for g in np.flatnonzero(m.geom_bodyid == self.object_body_id):
            if m.geom_contype[g] == 0:
                continue
            mesh = m.geom_dataid[g]
            v = m.mesh_vert[m.mesh_vertadr[mesh] : m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]]
            z = v @ d.geom_xmat[g].reshape(3, 3)[2] + d.geom_xpos[g][2]
            lowest = min(lowest, float(z.min()))
        return lowest

    def grasp_points_world(self, count: int = 400, seed: int = 0) -> np.ndarray:
        """Points (count, 3) [m] on the grasp region's surface, world frame, current pose."""
        return self._to_world(surface_points(self.spec, True, count, seed))

    def non_grasp_points_world(self, count: int = 400, seed: int = 0) -> np.ndarray:
        """Points (N, 3) [m] on the object's surface outside the grasp region, world frame."""
        return self._to_world(surface_points(self.spec, False, count, seed))

    def region_meshes_world(self) -> tuple[trimesh.Trimesh | None, trimesh.Trimesh | None]:
        """(grasp-region surface, rest of the object's surface) in the world, current pose."""
        T = self.object_pose()
        out = []
        for grasp in (True, False):
            meshes = [m for _, m, g, _ in visual_pieces(self.spec) if g == grasp]
            out.append(trimesh.util.concatenate(meshes).apply_transform(T) if meshes else None)
        return out[0], out[1]

    def _to_world(self, p: np.ndarray) -> np.ndarray:
        T = self.object_pose()
        return p @ T[:3, :3].T + T[:3, 3]

    # --- rendering -----------------------------------------------------------------------
    @property
    def renderer(self):
        """The scene's one ``SceneRenderer`` (created on first use)."""
        if self._renderer is None:
            from grasp_sim.world.render import SceneRenderer

            s = self.settings
            self._renderer = SceneRenderer(self.model, s.width, s.height, shadows=s.shadows)
        return self._renderer

    def render_rgb(self, camera: str = "left") -> np.ndarray:
        """RGB (H, W, 3) uint8 from "left", "right" or "overview"."""
        return self.renderer.rgb(self.data, camera)

    def render_stereo(self) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) RGB images (H, W, 3) uint8."""
        return self.render_rgb("left"), self.render_rgb("right")

    def render_depth(self, camera: str = "left") -> np.ndarray:
        """Depth (H, W) float32 [m] along the optical axis (OpenCV z)."""
        return self.renderer.depth(self.data, camera)

    def render_segmentation(self, camera: str = "left") -> np.ndarray:
        """Visible geom id (H, W) int32 per pixel, -1 for background."""
        return self.renderer.geom_ids(self.data, camera)

    def render_grasp_mask(self, camera: str = "left") -> np.ndarray:
        """Bool (H, W): pixels showing the object's grasp region."""
        return np.isin(self.render_segmentation(camera), self.grasp_geom_ids)

    def render_object_mask(self, camera: str = "left") -> np.ndarray:
        """Bool (H, W): pixels showing the object."""
        return np.isin(self.render_segmentation(camera), self.object_geom_ids)

    def render_masks(self, camera: str = "left") -> tuple[np.ndarray, np.ndarray]:
        """(grasp mask, object mask) from one segmentation render."""
        seg = self.render_segmentation(camera)
        return np.isin(seg, self.grasp_geom_ids), np.isin(seg, self.object_geom_ids)

    def close(self) -> None:
        """Frees the renderer's GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def build_scene(
    obj: ObjectSpec, rng: np.random.Generator, settings: SceneSettings = SceneSettings()
) -> Scene:
    """Composes and compiles a scene with ``obj`` on the table.

    Draws from ``rng``, in order: object x/y offset and yaw, camera jitter, lighting,
    colours. The same spec, seed and settings give the same scene.

    Args:
        obj: The object (``objects.get_object``).
        rng: Source of every random choice.
        settings: Build options.
    """
    import mujoco
    from dm_control import mjcf

    s = settings
    offset = rng.uniform(-1, 1, 2) * np.asarray(s.workspace_half_extent)
    yaw = math.radians(rng.uniform(*s.yaw_range_deg))
    jitter = cameras.jitter_transform(rng, s.camera_jitter_m, s.camera_jitter_deg)
    rig = cameras.make_rig(s.width, s.height, T_offset=jitter)

    root = mjcf.RootElement(model="grasp_scene")
    root.compiler.angle = "radian"
    root.option.timestep = s.timestep
    root.option.cone = "elliptic"  # less slip in grasps (facts.md)
    root.option.impratio = 10
    root.visual.__getattr__("global").offwidth = max(s.width, layout.IMAGE_WIDTH)
    root.visual.__getattr__("global").offheight = max(s.height, layout.IMAGE_HEIGHT)
    root.visual.quality.shadowsize = 2048 if s.shadows else 0

    _add_lighting(root, rng if s.randomize_lighting else None, s.shadows)
    _add_table(root, rng if s.randomize_colors else None)
    _add_cameras(root, rig)
    pos = np.array([*(layout.WORKSPACE_CENTER[:2] + offset), layout.TABLE_TOP_Z + PLACE_GAP_M])
    pos[2] -= min(float(h.vertices[:, 2].min()) for p in obj.parts for h in p.hulls)
    _add_object(root, obj, pos, yaw, rng if s.randomize_colors else None)
    if s.with_robot:
        from grasp_sim.world.robot import build_robot

        frame = root.attach(build_robot())
        frame.pos = layout.ARM_BASE_POS
        frame.quat = layout.ARM_BASE_QUAT

    model = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY)
    visual = [g for g in np.flatnonzero(model.geom_bodyid == body) if model.geom_group[g] == VISUAL_GROUP]
    grasp = [g for g in visual if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g).startswith("grasp_")]
    return Scene(model, data, rig, s, obj, body, np.array(grasp, int), np.array(visual, int), root)


# --- composition helpers -----------------------------------------------------------------


def _add_lighting(root, rng: np.random.Generator | None, shadows: bool) -> None:
    head = root.visual.headlight
    if rng is None:
        head.ambient, head.diffuse = (0.35,) * 3, (0.35,) * 3
        lights = [((0.3, -0.3, 1.5), 0.55), ((0.9, 0.4, 1.6), 0.35)]
    else:
        a = rng.uniform(0.2, 0.45)
        head.ambient, head.diffuse = (a,) * 3, (rng.uniform(0.15, 0.45),) * 3
        lights = []
        for _ in range(2):
            p = np.array([rng.uniform(-0.2, 1.2), rng.uniform(-0.9, 0.9), rng.uniform(1.3, 2.2)])
            lights.append((p, rng.uniform(0.2, 0.6)))
    head.specular = (0.1,) * 3
    for i, (p, strength) in enumerate(lights):
        d = np.asarray(layout.WORKSPACE_CENTER) - np.asarray(p)
        root.worldbody.add(
            "light", name=f"light{i}", pos=p, dir=d / np.linalg.norm(d), directional=True,
            diffuse=(strength,) * 3, specular=(0.2,) * 3, castshadow=shadows and i == 0,
        )


def _add_table(root, rng: np.random.Generator | None) -> None:
    top = rng.uniform(0.25, 0.75) * np.array([1.0, 0.85, 0.7]) if rng is not None else (0.55, 0.45, 0.35)
    floor = rng.uniform(0.2, 0.5) * np.ones(3) if rng is not None else (0.3, 0.3, 0.32)
    root.worldbody.add("geom", name="floor", type="plane", size=(3, 3, 0.1), rgba=(*floor, 1),
                       contype=0, conaffinity=0, group=VISUAL_GROUP)
    hx, hy = layout.TABLE_HALF_SIZE
    cx, cy = layout.TABLE_CENTER_XY
    t = layout.TABLE_THICKNESS
    table = root.worldbody.add("body", name="table", pos=(cx, cy, layout.TABLE_TOP_Z))
    table.add("geom", name="table_top", type="box", size=(hx, hy, t / 2), pos=(0, 0, -t / 2),
              rgba=(*top, 1), contype=TABLE_BITS[0], conaffinity=TABLE_BITS[1], group=VISUAL_GROUP)
    # The object's support: an infinite plane at the top surface, invisible (group 3).
    table.add("geom", name="table_plane", type="plane", size=(hx, hy, 0.01), rgba=(0, 0, 0, 0),
              contype=PLANE_BITS[0], conaffinity=PLANE_BITS[1], group=COLLISION_GROUP)
    leg = layout.TABLE_TOP_Z - t
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        table.add("geom", name=f"leg{i}", type="box", size=(0.025, 0.025, leg / 2),
                  pos=(sx * (hx - 0.05), sy * (hy - 0.05), -t - leg / 2), rgba=(*top * 0.8, 1),
                  contype=0, conaffinity=0, group=VISUAL_GROUP)


def _add_cameras(root, rig: cameras.StereoRig) -> None:
    for name in ("left", "right"):
        root.worldbody.add("camera", name=name, fovy=rig.fovy_deg, **cameras.mujoco_camera_attrs(rig.pose(name)))
    T = cameras.look_at(layout.OVERVIEW_POS, layout.OVERVIEW_LOOK_AT)
    root.worldbody.add("camera", name="overview", fovy=OVERVIEW_FOVY_DEG, **cameras.mujoco_camera_attrs(T))


# Base colours by material (RGB) and how they are varied.
_PALETTES = {
    "ceramic": [(0.92, 0.92, 0.9), (0.8, 0.2, 0.2), (0.2, 0.35, 0.75), (0.95, 0.8, 0.3), (0.3, 0.6, 0.4)],
    "glass": [(0.75, 0.85, 0.8), (0.55, 0.7, 0.55), (0.6, 0.45, 0.25), (0.8, 0.8, 0.85)],
    "metal": [(0.7, 0.7, 0.72), (0.5, 0.52, 0.55), (0.8, 0.75, 0.6), (0.25, 0.25, 0.28)],
    "plastic": [(0.1, 0.4, 0.85), (0.9, 0.3, 0.1), (0.2, 0.75, 0.3), (0.95, 0.95, 0.95), (0.6, 0.2, 0.7)],
    "wood": [(0.65, 0.45, 0.25), (0.85, 0.65, 0.3), (0.5, 0.3, 0.15)],
    "rubber": [(0.95, 0.6, 0.65), (0.95, 0.95, 0.92), (0.3, 0.5, 0.85), (0.15, 0.15, 0.15)],
    "paper": [(0.7, 0.55, 0.35), (0.9, 0.88, 0.82), (0.85, 0.2, 0.2)],
    "tape": [(0.6, 0.6, 0.62), (0.2, 0.2, 0.22)],
}
_SPECULAR = {"glass": 0.8, "metal": 0.9, "ceramic": 0.5, "plastic": 0.4}


def _draw_rgb(material: str, rng: np.random.Generator | None) -> np.ndarray:
    palette = _PALETTES.get(material, _PALETTES["plastic"])
    if rng is None:
        return np.array(palette[0])
    base = np.array(palette[rng.integers(len(palette))])
    return np.clip(base * rng.uniform(0.8, 1.15) + rng.normal(0, 0.04, 3), 0.02, 1.0)


def _add_object(root, obj: ObjectSpec, pos: np.ndarray, yaw: float, rng: np.random.Generator | None) -> None:
    mass, com, inertia = mass_properties(obj)
    quat = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    body = root.worldbody.add("body", name=OBJECT_BODY, pos=pos, quat=quat)
    body.add("freejoint", name="object_free")
    body.add("inertial", pos=com, mass=mass,
             fullinertia=[inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]])
    # One colour per material: the pieces of a part split by the grasp band must look alike,
    # or the label would be visible in the image.
    colours = {}
    for material in dict.fromkeys(p.material for p in obj.parts):
        rgb = _draw_rgb(material, rng)
        spec = _SPECULAR.get(material, 0.2)
        shine = rng.uniform(0.2, 0.8) if rng is not None else 0.5
        root.asset.add("material", name=f"mat_{material}", rgba=(*rgb, 1), specular=spec, shininess=shine)
        colours[material] = f"mat_{material}"
    for i, (name, mesh, grasp, material) in enumerate(visual_pieces(obj)):
        asset = root.asset.add("mesh", name=f"vis{i}", vertex=mesh.vertices.ravel(), face=mesh.faces.ravel(),
                               inertia="shell")
        geom_name = f"{'grasp' if grasp else 'visual'}_{i}_{name}"
        body.add("geom", name=geom_name, type="mesh", mesh=asset, material=colours[material],
                 contype=0, conaffinity=0, group=VISUAL_GROUP, mass=0)
    k = 0
    for part in obj.parts:
        for h in part.hulls:
            asset = root.asset.add("mesh", name=f"hull{k}", vertex=h.vertices.ravel())
            body.add("geom", name=f"collision_{k}_{part.name}", type="mesh", mesh=asset, contype=OBJECT_BITS[0],
                     conaffinity=OBJECT_BITS[1], group=COLLISION_GROUP, friction=OBJECT_FRICTION, condim=4,
                     rgba=(0.5, 0.5, 0.5, 0.3), mass=0)
            k += 1
