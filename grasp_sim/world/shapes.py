"""Mesh building blocks for the object library (trimesh: revolve, extrude, primitives).

Every function returns a ``trimesh.Trimesh`` in metres, in an object frame with z up.
The builders are deterministic (no randomness), so the library is reproducible.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh
from shapely.geometry import Polygon

SECTIONS = 40  # facets around a revolved shape: smooth at 640x480, cheap to compile


def revolve(profile: Sequence[tuple[float, float]], sections: int = SECTIONS) -> trimesh.Trimesh:
    """Solid of revolution about the z axis.

    Args:
        profile: (r, z) points [m], traversed so that the revolved surface faces outwards;
            start and end on the axis (r = 0) for a closed solid.
        sections: Facets around the axis.
    """
    pts = np.asarray(profile, dtype=float)
    mesh = trimesh.creation.revolve(pts, sections=int(sections))
    mesh.merge_vertices()
    if mesh.volume < 0:  # a profile traversed the other way round comes out inside-out
        mesh.invert()
    return mesh


def shell_profile(outer: Sequence[tuple[float, float]], wall: float, bottom: float):
    """(r, z) profile of an open vessel (cup, bowl) with wall thickness ``wall`` [m].

    Args:
        outer: Outer wall points (r, z) from the foot (z = 0) up to the rim, r > 0.
        wall: Wall thickness [m]; the inner wall is the outer one moved inwards.
        bottom: Thickness of the floor [m].

    Returns:
        A closed (r, z) profile: axis -> outer foot -> rim -> inner wall -> inner floor -> axis.
    """
    outer = [(float(r), float(z)) for r, z in outer]
    inner = [(max(r - wall, 1e-3), z) for r, z in outer if z >= bottom]
    inner_floor = (max(outer[0][0] - wall, 1e-3), bottom)
    return [(0.0, 0.0), *outer, *reversed(inner), inner_floor, (0.0, bottom)]


def box(extents: Sequence[float], center: Sequence[float] = (0, 0, 0)) -> trimesh.Trimesh:
    """Axis-aligned box with the given full extents [m] centred at ``center``."""
    return trimesh.creation.box(extents=np.asarray(extents, float), transform=_translation(center))


def cylinder(radius: float, z0: float, z1: float, sections: int = SECTIONS) -> trimesh.Trimesh:
    """Upright cylinder about the z axis from z0 to z1 [m]."""
    return trimesh.creation.cylinder(
        radius=radius, segment=[[0, 0, z0], [0, 0, z1]], sections=sections
    )


def rod(p0: Sequence[float], p1: Sequence[float], radius: float, sections: int = 12):
    """Cylinder between two points [m] (handle segments, pencil, hammer)."""
    return trimesh.creation.cylinder(radius=radius, segment=[list(p0), list(p1)], sections=sections)


def extrude(
    outline: Sequence[tuple[float, float]], z0: float, z1: float, holes=()
) -> trimesh.Trimesh:
    """Prism of a 2-D outline (x, y) [m] from z0 to z1, optionally with holes."""
    poly = Polygon(outline, holes=[list(h) for h in holes])
    mesh = trimesh.creation.extrude_polygon(poly, height=z1 - z0)
    mesh.apply_translation([0, 0, z0])
    return mesh


def regular_polygon(n: int, circumradius: float, phase: float = 0.0) -> list[tuple[float, float]]:
    """Vertices (x, y) [m] of a regular n-gon, counter-clockwise."""
    angles = phase + 2 * np.pi * np.arange(n) / n
    return [(circumradius * np.cos(a), circumradius * np.sin(a)) for a in angles]


def rounded_rect(width: float, depth: float, radius: float, per_corner: int = 6):
    """Outline (x, y) [m] of a rectangle width x depth with rounded corners, CCW."""
    hx, hy = width / 2 - radius, depth / 2 - radius
    pts = []
    for cx, cy, a0 in ((hx, hy, 0), (-hx, hy, 90), (-hx, -hy, 180), (hx, -hy, 270)):
        for a in np.radians(np.linspace(a0, a0 + 90, per_corner)):
            pts.append((cx + radius * np.cos(a), cy + radius * np.sin(a)))
    return pts


def ellipse(ax: float, ay: float, n: int = 32) -> list[tuple[float, float]]:
    """Outline (x, y) [m] of an ellipse with half axes ax, ay, CCW."""
    t = 2 * np.pi * np.arange(n) / n
    return list(zip(ax * np.cos(t), ay * np.sin(t), strict=True))


def arc_handle(
    x_low: float, x_high: float, z_low: float, z_high: float, reach: float, radius: float
) -> tuple[list[trimesh.Trimesh], list[trimesh.Trimesh]]:
    """A D-shaped handle on the +x side, as a chain of four rods (each one convex part).

    The rods start and end with horizontal stubs whose ends sit inside the body's wall,
    so the handle neither floats nor pokes through to the inside.

    Args:
        x_low, x_high: x [m] of the rod ends inside the wall at the lower and upper joints.
        z_low, z_high: Heights of the joints [m].
        reach: How far the handle's outer edge sticks out beyond the wall [m].
        radius: Rod radius [m].

    Returns:
        (rods, joint balls): the rods are the collision parts; the balls hide the gaps
        between rods (visual only, they lie inside the rods' hulls).
    """
    stub = 0.35 * reach
    zc, hz = (z_low + z_high) / 2, (z_high - z_low) / 2
    t = np.array([-np.pi / 2, 0.0, np.pi / 2])
    xb = np.interp(t, [-np.pi / 2, np.pi / 2], [x_low, x_high])
    arc = np.stack([xb + stub + (reach - stub) * np.cos(t), np.zeros(3), zc + hz * np.sin(t)], 1)
    pts = np.vstack([[x_low, 0, z_low], arc, [x_high, 0, z_high]])
    rods = [rod(pts[i], pts[i + 1], radius) for i in range(len(pts) - 1)]
    balls = [trimesh.creation.icosphere(1, radius).apply_translation(p) for p in pts[1:-1]]
    return rods, balls


def hull(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Convex hull of a mesh (one collision part)."""
    return mesh.convex_hull


def band(
    mesh: trimesh.Trimesh, z0: float, z1: float
) -> tuple[trimesh.Trimesh | None, trimesh.Trimesh | None]:
    """Splits a surface mesh into the part inside the height band [z0, z1] and the rest.

    The cut follows the planes exactly, so a grasp-region mask made from the two parts has
    sharp borders. Returns (inside, outside); either may be None when empty.
    """
    lo, hi = mesh.bounds[:, 2]
    if z0 <= lo and z1 >= hi:
        return mesh, None
    if z1 <= lo or z0 >= hi:
        return None, mesh
    inside = mesh
    if z0 > lo:
        inside = trimesh.intersections.slice_mesh_plane(inside, [0, 0, 1], [0, 0, z0])
    if z1 < hi:
        inside = trimesh.intersections.slice_mesh_plane(inside, [0, 0, -1], [0, 0, z1])
    below = (
        trimesh.intersections.slice_mesh_plane(mesh, [0, 0, -1], [0, 0, z0]) if z0 > lo else None
    )
    above = trimesh.intersections.slice_mesh_plane(mesh, [0, 0, 1], [0, 0, z1]) if z1 < hi else None
    rest = [m for m in (below, above) if m is not None and len(m.faces)]
    outside = trimesh.util.concatenate(rest) if rest else None
    return (inside if len(inside.faces) else None), outside


def _translation(offset: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = offset
    return T
