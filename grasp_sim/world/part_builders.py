"""Part builders for the object library: parts from meshes, open vessels, handles, copies.

Each returns ``Part`` values (see ``object_spec``) built with ``shapes``; the catalogue of
named objects (``library``) combines them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import replace

import numpy as np
import trimesh

from grasp_sim.world import shapes as sh
from grasp_sim.world.object_spec import GraspRule, Part


def part(
    name: str,
    visual: trimesh.Trimesh,
    material: str,
    grasp: GraspRule = "none",
    hulls: Sequence[trimesh.Trimesh] | None = None,
    share: float | None = None,
) -> Part:
    """A part that collides as the hull of its visual, unless ``hulls`` are given."""
    if hulls is None:
        hulls = (sh.hull(visual),)
    return Part(name, visual, tuple(hulls), material, grasp, share)


def vessel(
    outer: Sequence[tuple[float, float]],
    wall: float,
    bottom: float,
    material: str,
    grasp: GraspRule = "none",
    name: str = "body",
) -> Part:
    """An open vessel: a thin revolved shell that collides as its solid hull."""
    visual = sh.revolve(sh.shell_profile(outer, wall, bottom))
    return part(name, visual, material, grasp)


def handle(
    x_low: float,
    x_high: float,
    z_low: float,
    z_high: float,
    reach: float,
    radius: float,
    material: str,
    grasp: GraspRule = "all",
) -> Part:
    """A D-shaped handle part (``shapes.arc_handle``, sizes [m]) that collides as its rods."""
    rods, balls = sh.arc_handle(x_low, x_high, z_low, z_high, reach, radius)
    return part(
        "handle",
        trimesh.util.concatenate(rods + balls),
        material,
        grasp,
        [r.convex_hull for r in rods],
    )


def shifted(
    parts: Iterable[Part], dx: float = 0.0, dy: float = 0.0, suffix: str = ""
) -> list[Part]:
    """Copies of the parts moved by (dx, dy) [m], their names given ``suffix``."""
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
