"""The object spec type: an object as named parts, each with a surface, hulls and a grasp rule.

Object frame: z up, the lowest point at z = 0, the footprint centred on the origin.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

CLASSES = ("training", "novel", "validation")
MATERIALS = ("ceramic", "glass", "metal", "plastic", "wood", "rubber", "paper", "tape")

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


def _bounds(parts) -> tuple[np.ndarray, np.ndarray]:
    b = np.array([p.visual.bounds for p in parts])
    return b[:, 0].min(0), b[:, 1].max(0)
