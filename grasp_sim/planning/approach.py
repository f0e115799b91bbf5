"""Where the hand goes for a grasp point: an approach from the robot's right (-y).

The palm faces +y (tool z = +y), the fingers close in the horizontal plane: F1 and F2
side by side (one above the other) on one side of the object, the thumb F3 on the
other, so that the three fingers wrap around an upright object (cylindrical power grasp).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasp_sim.world import layout


@dataclass(frozen=True)
class ApproachSettings:
    """How the grasp and pre-grasp poses follow from a target point.

    Attributes:
        depth_m: The grasp centre goes this far past the target surface point along the
            approach (+y). The palm is 0.036 m behind the grasp centre, so 0.03 stops the
            palm 6 mm short of the surface.
        standoff_m: The pre-grasp is this far back (-y) from the grasp pose: clear of
            the object with the fingers open (they reach 0.126 m out of the palm).
        drop_m: The grasp centre goes this far below the target point: a point picked
            as the upper-rightmost of a grasp region lies near the region's top edge, and
            centring the fingers a little lower keeps all three on the object.
        min_height_m: Lowest grasp centre above the table top: the palm and the lower
            finger (both reach 0.0375 m below the centre) stay clear of the table.
        thumb_far: Thumb (F3) on the far side (+x) of the object; else on the near side.
    """

    depth_m: float = 0.03
    standoff_m: float = 0.10
    drop_m: float = 0.03
    min_height_m: float = 0.04
    thumb_far: bool = True


DEFAULT_APPROACH = ApproachSettings()


@dataclass(frozen=True)
class GraspPoses:
    """World poses (4, 4) of the tool frame: pre-grasp, then grasp."""

    pregrasp: np.ndarray
    grasp: np.ndarray


def approach_rotation(thumb_far: bool = True) -> np.ndarray:
    """Tool orientation (3, 3) for the approach from the right: tool z = world +y.

    The tool's x axis points from the thumb towards F1/F2, so ``thumb_far`` gives x = -x.
    """
    z = np.array([0.0, 1.0, 0.0])
    x = np.array([-1.0, 0.0, 0.0]) if thumb_far else np.array([1.0, 0.0, 0.0])
    return np.column_stack([x, np.cross(z, x), z])


def grasp_poses(
    target_world: np.ndarray, settings: ApproachSettings = DEFAULT_APPROACH
) -> GraspPoses:
    """Pre-grasp and grasp poses for a grasp point on the object's right-hand surface.

    Args:
        target_world: (3,) grasp point [m], world frame (a point on the object surface
            facing -y, e.g. the triangulated upper-rightmost good pixel).
        settings: Offsets.

    Returns:
        GraspPoses, tool frame in the world.
    """
    p = np.asarray(target_world, dtype=float).copy()
    R = approach_rotation(settings.thumb_far)
    p[2] = max(p[2] - settings.drop_m, layout.TABLE_TOP_Z + settings.min_height_m)
    grasp = np.eye(4)
    grasp[:3, :3] = R
    grasp[:3, 3] = p + R[:, 2] * settings.depth_m
    pre = grasp.copy()
    pre[:3, 3] = grasp[:3, 3] - R[:, 2] * settings.standoff_m
    return GraspPoses(pregrasp=pre, grasp=grasp)
