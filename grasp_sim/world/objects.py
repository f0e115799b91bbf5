"""The object library: realistic household objects with labelled grasp regions.

Each object is a set of parts built with trimesh (see ``shapes``). A part has a visual
surface, a few convex collision pieces (their hulls) and a grasp rule: the whole part,
nothing, or a height band. The grasp region is rendered as separate visual geoms so
that its mask is a segmentation render restricted to those geoms (``scene``).

Object frame: z up, the lowest point at z = 0, the footprint centred on the origin.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import trimesh

from grasp_sim.exceptions import ConfigError, MeshError, UnknownNameError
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


@functools.lru_cache(maxsize=64)  # cutting the bands costs ms; a spec never changes
def visual_pieces(spec: ObjectSpec) -> tuple[tuple[str, trimesh.Trimesh, bool, str], ...]:
    """Splits the parts into visual pieces that are wholly inside or outside the grasp region.

    Returns:
        (piece name, mesh, in grasp region, material) for every non-empty piece. The meshes
        are shared (cached): copy one before changing it.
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
    return tuple(pieces)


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


def surface_points(
    spec: ObjectSpec, grasp: bool = True, count: int = 400, seed: int = 0
) -> np.ndarray:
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
        ConfigError: A malformed band, or one that misses the object.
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
            raise ConfigError(f"bad grasp region {region!r}; expected z0:z1 in metres") from None
        if not (math.isfinite(z0) and math.isfinite(z1) and z0 < z1):
            raise ConfigError(f"bad grasp region {region!r}; need finite z0 < z1 [m]")
        if z1 <= 0 or z0 >= h:
            raise ConfigError(f"grasp region {region!r} misses the object (0 to {h:.3f} m high)")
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
        spec,
        parts=tuple(replace(p, grasp="all" if p.name in names else "none") for p in spec.parts),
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
        ConfigError: A malformed grasp region.
    """
    text = str(name_or_path)
    library = globals().get("OBJECTS") or __getattr__("OBJECTS")
    if text in library:
        spec = library[text]
    elif _looks_like_path(text):
        spec = load_mesh_object(Path(text))
        grasp_region = grasp_region or "top"
    else:
        raise UnknownNameError("object", text, library)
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
        raise MeshError(
            f"cannot load mesh {path}: {type(exc).__name__}: {exc}".splitlines()[0]
        ) from None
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


OBJECTS: dict[str, ObjectSpec]  # name -> spec; built on first access (below)


def __getattr__(name: str):
    # OBJECTS is built on first use (PEP 562): the catalogue imports the types above, and a
    # lazy registry keeps `import grasp_sim.world.objects` cheap.
    if name == "OBJECTS":
        from grasp_sim.world.library import build_library

        globals()["OBJECTS"] = registry = build_library()
        return registry
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# Objects the WAM trials use (paper V.C): trained eraser and mug, five novel ones.
VALIDATION_OBJECTS = (
    "eraser",
    "mug",
    "plastic_water_bottle",
    "steel_water_bottle",
    "shampoo_bottle",
    "hexagonal_mug",
    "box",
)
