"""The object library: realistic household objects with labelled grasp regions.

Each object is a set of parts built with trimesh (see ``shapes``). A part has a visual
surface, a few convex collision pieces (their hulls) and a grasp rule: the whole part,
nothing, or a height band. The grasp region is rendered as separate visual geoms so
that its mask is a segmentation render restricted to those geoms (``scene``).

Object frame: z up, the lowest point at z = 0, the footprint centred on the origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import trimesh

from grasp_sim.exceptions import MeshError, UnknownNameError
from grasp_sim.world import shapes as sh

CLASSES = ("training", "novel", "validation")
MATERIALS = ("ceramic", "glass", "metal", "plastic", "wood", "rubber", "paper", "tape")
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb")
# A user mesh: sizes outside this range are almost surely in the wrong unit (mm, or cm).
MESH_MIN_EXTENT_M, MESH_MAX_EXTENT_M = 0.01, 1.0
MESH_DENSITY = 400.0  # [kg/m^3] default for a user mesh's hull (a hollow household object)
MESH_MASS_RANGE_KG = (0.02, 0.5)  # the hand holds 0.5 kg (issue 3)
MESH_MAX_PARTS = 8  # collision pieces kept for a user mesh (largest first), for speed
TOP_FRACTION = 0.30  # "top" grasp region: the upper 30% of the object's height

# A grasp rule: "all", "none", or a height band (z0, z1) [m] in the object frame.
GraspRule = str | tuple[float, float]


@dataclass(frozen=True, eq=False)
class Part:
    """One piece of an object.

    Attributes:
        name: Part name, unique within the object ("body", "handle", ...).
        visual: Visual surface [m], object frame.
        hulls: Convex collision pieces [m]; empty for visual-only decoration.
        material: One of MATERIALS; the scene draws colours for it.
        grasp: "all", "none" or a height band (z0, z1) [m] of good grasping points.
        mass_share: Fraction of the object's mass; None shares by hull volume.
    """

    name: str
    visual: trimesh.Trimesh
    hulls: tuple[trimesh.Trimesh, ...]
    material: str
    grasp: GraspRule = "none"
    mass_share: float | None = None


@dataclass(frozen=True, eq=False)
class ObjectSpec:
    """An object of the library or a user's mesh.

    Attributes:
        name: Registry name (or the mesh file's stem).
        cls: "training", "novel" or "validation".
        parts: The object's parts (object frame, lowest point at z = 0).
        mass_kg: Total mass [kg].
        description: One line for humans.
        source: "library" or the mesh path.
        size_m: Bounding-box extents (x, y, z) [m], computed from the parts.
    """

    name: str
    cls: str
    parts: tuple[Part, ...]
    mass_kg: float
    description: str = ""
    source: str = "library"
    size_m: tuple[float, float, float] = field(init=False)

    def __post_init__(self) -> None:
        lo, hi = _bounds(self.parts)
        object.__setattr__(self, "size_m", tuple(float(v) for v in hi - lo))

    @property
    def height_m(self) -> float:
        """Height of the object [m]."""
        return self.size_m[2]


def visual_pieces(spec: ObjectSpec) -> list[tuple[str, trimesh.Trimesh, bool, str]]:
    """Splits the parts into visual pieces that are wholly inside or outside the grasp region.

    Returns:
        (piece name, mesh, in grasp region, material) for every non-empty piece.
    """
    pieces = []
    for part in spec.parts:
        if part.grasp == "all":
            pieces.append((part.name, part.visual, True, part.material))
        elif part.grasp == "none":
            pieces.append((part.name, part.visual, False, part.material))
        else:
            inside, outside = sh.band(part.visual, *part.grasp)
            if inside is not None:
                pieces.append((f"{part.name}_grasp", inside, True, part.material))
            if outside is not None:
                pieces.append((part.name, outside, False, part.material))
    return pieces


def mass_properties(spec: ObjectSpec) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass (3,) [m] and inertia (3, 3) [kg m^2] about it, from the hulls."""
    parts = [p for p in spec.parts if p.hulls]
    volumes = np.array([sum(h.volume for h in p.hulls) for p in parts])
    shares = np.array([p.mass_share if p.mass_share is not None else np.nan for p in parts])
    free = np.isnan(shares)
    left = 1.0 - np.nansum(shares)
    shares[free] = left * volumes[free] / volumes[free].sum() if free.any() else 0.0
    shares /= shares.sum()
    masses, coms, inertias = [], [], []
    for part, share, volume in zip(parts, shares, volumes, strict=True):
        for h in part.hulls:
            m = spec.mass_kg * share * h.volume / volume
            masses.append(m)
            coms.append(h.center_mass)
            inertias.append(h.moment_inertia * m / h.mass)  # trimesh: density 1
    masses, coms = np.array(masses), np.array(coms)
    com = masses @ coms / masses.sum()
    inertia = np.zeros((3, 3))
    for m, c, inertia_c in zip(masses, coms, inertias, strict=True):
        d = c - com
        inertia += inertia_c + m * (d @ d * np.eye(3) - np.outer(d, d))  # parallel axes
    return float(masses.sum()), com, inertia


def surface_points(spec: ObjectSpec, grasp: bool = True, count: int = 400, seed: int = 0) -> np.ndarray:
    """Points spread over the surface inside (grasp=True) or outside the grasp region.

    Args:
        spec: The object.
        grasp: Which side of the region to sample.
        count: Number of points (area-weighted over the pieces).
        seed: Sampling seed (the same seed gives the same points).

    Returns:
        Points in the object frame, shape (count, 3) [m]; (0, 3) when that side is empty.
    """
    meshes = [m for _, m, g, _ in visual_pieces(spec) if g == grasp]
    if not meshes:
        return np.zeros((0, 3))
    points, _ = trimesh.sample.sample_surface(trimesh.util.concatenate(meshes), count, seed=seed)
    return np.asarray(points)


def with_grasp_region(spec: ObjectSpec, region: str) -> ObjectSpec:
    """Replaces the object's grasp region.

    Args:
        region: "all"; "top" (the upper 30% of the height); a height band "z0:z1" in metres
            above the object's lowest point; or comma-separated part names ("handle").

    Raises:
        UnknownNameError: The region names no part and is no other form.
    """
    region = region.strip()
    h = spec.height_m
    if region == "all":
        rule: GraspRule | None = "all"
    elif region == "top":
        rule = ((1.0 - TOP_FRACTION) * h, h + 1.0)
    elif ":" in region:
        try:
            z0, z1 = (float(v) for v in region.split(":"))
        except ValueError:
            raise MeshError(f"bad grasp region {region!r}; expected z0:z1 in metres") from None
        if not (math.isfinite(z0) and math.isfinite(z1) and z0 < z1):
            raise MeshError(f"bad grasp region {region!r}; need finite z0 < z1 [m]")
        rule = (z0, z1)
    else:
        rule = None
    if rule is not None:
        return replace(spec, parts=tuple(replace(p, grasp=rule) for p in spec.parts))
    names = {n.strip() for n in region.split(",")}
    known = {p.name for p in spec.parts}
    if not names <= known:
        raise UnknownNameError("grasp region", region, [*known, "all", "top", "z0:z1"])
    return replace(
        spec, parts=tuple(replace(p, grasp="all" if p.name in names else "none") for p in spec.parts)
    )


def get_object(name_or_path: str | Path, grasp_region: str | None = None) -> ObjectSpec:
    """A library object by name, or a user's mesh file (OBJ/STL in metres).

    Args:
        name_or_path: A key of OBJECTS, or a mesh path (anything with a mesh suffix or a
            path separator, or an existing file).
        grasp_region: Optional override, see ``with_grasp_region``. A user mesh defaults
            to "top".

    Raises:
        UnknownNameError: Not a known name (the message lists them).
        MeshError: A mesh that is missing, empty, not a mesh, absurdly scaled or unloadable.
    """
    text = str(name_or_path)
    if text in OBJECTS:
        spec = OBJECTS[text]
    elif _looks_like_path(text):
        spec = load_mesh_object(Path(text))
        grasp_region = grasp_region or "top"
    else:
        raise UnknownNameError("object", text, OBJECTS)
    return with_grasp_region(spec, grasp_region) if grasp_region else spec


def load_mesh_object(path: Path, cls: str = "novel") -> ObjectSpec:
    """Makes an ObjectSpec from a mesh file (metres, z up).

    Collision: the convex hull of each connected component, at most MESH_MAX_PARTS of them
    (largest first); a single non-convex piece collides as its hull. (coacd would give a
    finer decomposition but costs seconds a mesh; hulls keep scene builds fast.)
    Mass: MESH_DENSITY times the hull volume, clipped to MESH_MASS_RANGE_KG.
    Grasp region: none (``get_object`` applies "top" by default).
    """
    if not path.is_file():
        raise MeshError(f"mesh file not found: {path}")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(f"not a mesh file: {path} (expected {', '.join(MESH_SUFFIXES)})")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds for a broken file
        raise MeshError(f"cannot load mesh {path}: {type(exc).__name__}: {exc}".splitlines()[0]) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0 or len(mesh.vertices) < 4:
        raise MeshError(f"mesh {path} is empty (no triangles)")
    if not np.isfinite(mesh.vertices).all():
        raise MeshError(f"mesh {path} has non-finite vertices")
    extent = float(mesh.extents.max())
    if not MESH_MIN_EXTENT_M <= extent <= MESH_MAX_EXTENT_M:
        raise MeshError(
            f"mesh {path} is {extent:g} m across; expected {MESH_MIN_EXTENT_M:g} to "
            f"{MESH_MAX_EXTENT_M:g} m (is it in metres?)"
        )
    lo, hi = mesh.bounds
    mesh = mesh.copy()
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    hulls = _component_hulls(mesh)
    if not hulls:
        raise MeshError(f"mesh {path} is flat (no volume to collide with)")
    volume = sum(h.volume for h in hulls)
    mass = float(np.clip(MESH_DENSITY * volume, *MESH_MASS_RANGE_KG))
    part = Part("mesh", mesh, tuple(hulls), "plastic")
    return ObjectSpec(path.stem, cls, (part,), mass, f"user mesh {path.name}", str(path))


def _component_hulls(mesh: trimesh.Trimesh) -> list[trimesh.Trimesh]:
    pieces = mesh.split(only_watertight=False) if len(mesh.faces) < 200_000 else [mesh]
    hulls = []
    for piece in pieces:
        try:
            with np.errstate(invalid="ignore", divide="ignore"):  # flat pieces have no volume
                h = piece.convex_hull
                volume = h.volume
        except Exception:  # qhull fails on flat or degenerate pieces: they cannot collide
            continue
        if volume > 1e-9:
            hulls.append(h)
    return sorted(hulls, key=lambda h: -h.volume)[:MESH_MAX_PARTS]


def _looks_like_path(text: str) -> bool:
    return Path(text).suffix.lower() in MESH_SUFFIXES or "/" in text or Path(text).is_file()


def _bounds(parts) -> tuple[np.ndarray, np.ndarray]:
    b = np.array([p.visual.bounds for p in parts])
    return b[:, 0].min(0), b[:, 1].max(0)


# ---------------------------------------------------------------------------------------------
# The library. Sizes and masses: typical household items (estimates, noted per object).


def _part(name, visual, material, grasp="none", hulls=None, share=None) -> Part:
    if hulls is None:
        hulls = (sh.hull(visual),)
    return Part(name, visual, tuple(hulls), material, grasp, share)


def _vessel(outer, wall, bottom, material, grasp="none", name="body") -> Part:
    """An open vessel: a thin revolved shell that collides as its solid hull."""
    visual = sh.revolve(sh.shell_profile(outer, wall, bottom))
    return _part(name, visual, material, grasp)


def _handle(x_low, x_high, z_low, z_high, reach, radius, material, grasp="all") -> Part:
    rods, balls = sh.arc_handle(x_low, x_high, z_low, z_high, reach, radius)
    return _part("handle", trimesh.util.concatenate(rods + balls), material, grasp, [r.convex_hull for r in rods])


def _shifted(parts, dx=0.0, dy=0.0, suffix=""):
    out = []
    for p in parts:
        T = np.eye(4)
        T[:2, 3] = dx, dy
        out.append(
            replace(
                p,
                name=p.name + suffix,
                visual=p.visual.copy().apply_transform(T),
                hulls=tuple(h.copy().apply_transform(T) for h in p.hulls),
            )
        )
    return out


def _mug_parts(material="ceramic"):
    # Typical 330 ml mug: 80 mm across, 95 mm tall; handle 30 mm out. Grasp: the handle
    # and the upper 35% of the body (a hand grasps a mug by either).
    body = _vessel([(0.039, 0.0), (0.040, 0.003), (0.040, 0.095)], 0.004, 0.006, material, (0.062, 0.2))
    return [body, _handle(0.038, 0.038, 0.02, 0.078, 0.030, 0.0055, material)]


def _tea_cup_parts():
    # Tea cup: 84 mm rim, 62 mm tall, flared; small handle. Grasp: the handle.
    outer = [(0.024, 0.0), (0.026, 0.006), (0.034, 0.035), (0.042, 0.062)]
    return [_vessel(outer, 0.003, 0.005, "ceramic"), _handle(0.0283, 0.0369, 0.02, 0.05, 0.022, 0.004, "ceramic")]


def _pencil_parts():
    # HB pencil: 175 mm long, 7.5 mm across the flats, lying on a flat. Grasp: the middle.
    r_flat = 0.0075 / 2
    hexagon = sh.regular_polygon(6, r_flat / math.cos(math.pi / 6), phase=math.pi / 6)
    to_x = trimesh.transformations.rotation_matrix(math.pi / 2, [0, 1, 0])  # prism axis z -> x

    def segment(x0, x1):
        m = sh.extrude(hexagon, x0, x1)  # rotated about y, the prism's z becomes x
        m.apply_transform(to_x)
        return m.apply_translation([0, 0, r_flat])

    tip_pts = np.vstack([segment(0.07, 0.0701).vertices, [[0.0875, 0, r_flat]]])
    tip = trimesh.convex.convex_hull(tip_pts)
    return [
        _part("end", segment(-0.0875, -0.03), "wood"),
        _part("middle", segment(-0.03, 0.03), "wood", "all"),
        _part("front", segment(0.03, 0.07), "wood"),
        _part("tip", tip, "wood"),
    ]


def _build_library() -> dict[str, ObjectSpec]:
    objs: list[ObjectSpec] = []

    def add(name, cls, parts, mass, description):
        objs.append(ObjectSpec(name, cls, tuple(parts), mass, description))

    # --- training classes (Saxena's synthetic set) ---
    bowl = [(0.035, 0.0), (0.040, 0.004), (0.065, 0.035), (0.078, 0.060), (0.080, 0.065)]
    add("cereal_bowl", "training", [_vessel(bowl, 0.005, 0.006, "ceramic", (0.052, 0.2))], 0.30,
        "ceramic bowl 160 mm across; grasp: the rim")
    add("eraser", "training", [_part("body", sh.box((0.060, 0.024, 0.018), (0, 0, 0.009)), "rubber", (0.009, 0.1))],
        0.035, "block eraser 60x24x18 mm; grasp: its upper half")
    martini_bowl = sh.revolve([(0, 0.100), (0.007, 0.100), (0.058, 0.172), (0.055, 0.172), (0, 0.108)])
    add("martini_glass", "training", [
        _part("base", sh.cylinder(0.037, 0.0, 0.005), "glass", share=0.35),
        _part("stem", sh.cylinder(0.0045, 0.005, 0.1005, sections=16), "glass", "all", share=0.15),
        _part("bowl", martini_bowl, "glass", share=0.5),
    ], 0.20, "martini glass 172 mm tall; grasp: the stem")
    add("mug", "training", _mug_parts(), 0.33, "330 ml mug; grasp: handle and upper body")
    add("stapler", "training", [
        _part("base", sh.box((0.16, 0.038, 0.012), (0, 0, 0.006)), "metal", share=0.45),
        _part("arm", sh.box((0.15, 0.032, 0.018), (0.005, 0, 0.023)), "plastic", "all", share=0.40),
        _part("hinge", sh.box((0.025, 0.034, 0.02), (-0.0675, 0, 0.022)), "plastic", share=0.15),
    ], 0.25, "desk stapler 160 mm long; grasp: the top arm")
    add("tea_cup", "training", _tea_cup_parts(), 0.18, "tea cup 84 mm rim; grasp: the handle")
    add("pencil", "training", _pencil_parts(), 0.007, "HB pencil lying down; grasp: the middle")
    two_cups = _shifted(_tea_cup_parts(), dy=0.05, suffix="") + _shifted(_tea_cup_parts(), dy=-0.05, suffix="_2")
    add("two_tea_cups", "training", two_cups, 0.36, "two tea cups side by side; grasp: the handles")
    two_mugs = _shifted(_mug_parts(), dy=0.046) + _shifted(_mug_parts(), dy=-0.046, suffix="_2")
    add("two_mugs", "training", two_mugs, 0.66, "two mugs side by side; grasp: handles and upper bodies")

    # --- novel classes (the paper's "real" images) ---
    wine = [(0, 0), (0.036, 0), (0.037, 0.005), (0.037, 0.19), (0.030, 0.215), (0.016, 0.24),
            (0.0135, 0.25), (0.0135, 0.295), (0.015, 0.30), (0, 0.30)]
    add("bottle", "novel", [_part("body", sh.revolve(wine), "glass", (0.22, 0.4))], 0.50,
        "glass bottle 300 mm tall; grasp: the neck")
    keys = trimesh.util.concatenate([
        sh.box((0.013, 0.010, 0.002), (-0.027 + 0.018 * i, -0.06 + 0.017 * j, 0.017))
        for i in range(4) for j in range(5)
    ])
    add("calculator", "novel", [
        _part("body", sh.extrude(sh.rounded_rect(0.085, 0.16, 0.008), 0.0, 0.016), "plastic", (0.002, 0.0155)),
        _part("display", sh.box((0.065, 0.03, 0.001), (0, 0.05, 0.0165)), "glass", hulls=()),
        _part("keys", keys, "rubber", hulls=()),
    ], 0.10, "pocket calculator 85x160 mm; grasp: its side walls")
    add("small_cup", "novel", [_vessel([(0.020, 0), (0.021, 0.004), (0.026, 0.045)], 0.0025, 0.004, "ceramic",
                                       (0.030, 0.1))], 0.06, "espresso cup 52 mm rim; grasp: the rim")
    add("hammer", "novel", [
        _part("handle", sh.box((0.26, 0.026, 0.030), (0.0, 0, 0.015)), "wood", "all", share=0.3),
        _part("head", sh.box((0.032, 0.11, 0.032), (0.146, 0, 0.016)), "metal", share=0.7),
    ], 0.55, "claw hammer lying down; grasp: the handle")
    add("shampoo_bottle", "novel", [
        _part("body", sh.extrude(sh.ellipse(0.033, 0.02), 0.0, 0.17), "plastic", (0.085, 0.155)),
        _part("cap", sh.cylinder(0.013, 0.17, 0.195, sections=24), "plastic"),
    ], 0.35, "shampoo bottle 195 mm tall, 66x40 mm; grasp: the upper body")
    tape = [(0.038, 0.0), (0.055, 0.0), (0.055, 0.048), (0.038, 0.048), (0.038, 0.0)]
    add("duct_tape", "novel", [_part("roll", sh.revolve(tape), "tape", "all")], 0.16,
        "roll of duct tape 110 mm across; grasp: the roll")

    # --- validation extras (the WAM trials) ---
    pet = [(0, 0), (0.031, 0), (0.033, 0.004), (0.033, 0.16), (0.030, 0.175), (0.016, 0.20),
           (0.014, 0.205), (0.014, 0.225), (0, 0.225)]
    add("plastic_water_bottle", "validation", [_part("body", sh.revolve(pet), "plastic", (0.09, 0.165))], 0.25,
        "500 ml PET bottle, 66 mm across; grasp: the upper body")
    add("steel_water_bottle", "validation", [
        _part("body", sh.cylinder(0.036, 0.0, 0.225), "metal", (0.11, 0.21), share=0.9),
        _part("cap", sh.cylinder(0.030, 0.225, 0.25, sections=24), "plastic", share=0.1),
    ], 0.45, "steel bottle 72 mm across, 250 mm tall; grasp: the upper body")
    hex_out = sh.regular_polygon(6, 0.042, phase=math.pi / 6)
    hex_in = sh.regular_polygon(6, 0.037, phase=math.pi / 6)
    hex_visual = trimesh.util.concatenate([sh.extrude(hex_out, 0.0, 0.006), sh.extrude(hex_out, 0.006, 0.10, [hex_in])])
    hex_body = _part("body", hex_visual, "ceramic", (0.066, 0.2), hulls=[sh.extrude(hex_out, 0.0, 0.10)])
    add("hexagonal_mug", "validation", [hex_body, _handle(0.034, 0.034, 0.025, 0.083, 0.030, 0.0055, "ceramic")], 0.35,
        "hexagonal mug 73 mm across the flats; grasp: handle and upper body")
    add("box", "validation", [_part("body", sh.box((0.065, 0.08, 0.13), (0, 0, 0.065)), "paper", (0.065, 0.125))],
        0.20, "cardboard box 65x80x130 mm; grasp: the upper half of the sides")

    # The trained eraser is also a validation object; keep its class as trained (paper).
    return {o.name: o for o in objs}


OBJECTS: dict[str, ObjectSpec] = _build_library()
# Objects the WAM trials use (paper V.C): trained eraser and mug, five novel ones.
VALIDATION_OBJECTS = (
    "eraser", "mug", "plastic_water_bottle", "steel_water_bottle", "shampoo_bottle", "hexagonal_mug", "box",
)
