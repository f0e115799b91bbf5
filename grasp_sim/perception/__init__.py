"""Perception: stereo triangulation of the chosen grasp pixel."""

from grasp_sim.perception.stereo import (
    DEFAULT_SETTINGS,
    CalibratedRig,
    Rectification,
    StereoPoint,
    StereoSettings,
    compute_disparity,
    rectified_pixel,
    rectify,
    triangulate,
    triangulate_pixel,
)

__all__ = [
    "DEFAULT_SETTINGS",
    "CalibratedRig",
    "Rectification",
    "StereoPoint",
    "StereoSettings",
    "compute_disparity",
    "rectified_pixel",
    "rectify",
    "triangulate",
    "triangulate_pixel",
]
