"""The energy maps the features read: channels, their extension, responses and energies.

Channels: the 8-bit Y of YCbCr (OpenCV's RGB2GRAY), or Y, Cb, Cr (RGB2YCrCb) for sets with
colour filters, each scaled to [0, 1].

Border rule ("pad once"): each channel is extended by OpenCV's reflect-101
(``dcb|abcd|cba``) by ``fs.pad`` = largest filter radius + window radius; responses and
energies are computed on the extended image, and a window that leaves the image reads the
energies there. So every pixel of the image, borders included, has a full feature vector.
The downscaled copies follow the same rule with the filter radius alone.
"""

from __future__ import annotations

import cv2
import numpy as np

from grasp_sim.vision.features import FeatureSet
from grasp_sim.vision.filters import Energy, Filter, apply_energy
from grasp_sim.vision.image import luma8, to_unit, ycbcr8

_CHANNEL_INDEX = {"Y": 0, "Cb": 1, "Cr": 2}


def channels8(image: np.ndarray, fs: FeatureSet) -> np.ndarray:
    """The 8-bit channels ``fs`` reads, shape (H, W, C): Y alone, or Y, Cb, Cr for colour."""
    return ycbcr8(image) if fs.uses_color else luma8(image)[..., None]


def extended_planes(channels: np.ndarray, pad: int) -> dict[str, np.ndarray]:
    """Each channel extended by ``pad`` (reflect-101) as contiguous float32 in [0, 1].

    Args:
        channels: Shape (H, W, C), uint8 or float32 in [0, 1], C in {1, 3} (Y[, Cb, Cr]).
        pad: Extension on every side [px].

    Returns:
        ``{"Y": ..., "Cb": ..., "Cr": ...}`` (the ones present), each (H + 2 pad, W + 2 pad).
    """
    planes = {}
    for name, index in _CHANNEL_INDEX.items():
        if index >= channels.shape[2]:
            break
        plane = cv2.copyMakeBorder(
            np.ascontiguousarray(channels[..., index]), pad, pad, pad, pad, cv2.BORDER_REFLECT_101
        )
        planes[name] = to_unit(plane) if plane.dtype == np.uint8 else plane
    return planes


def filter_energy(
    plane: np.ndarray, filt: Filter, energy: Energy, out: np.ndarray | None = None
) -> np.ndarray:
    """Energy of ``filt`` on a (extended) float32 plane, same size, float32.

    The outermost ``filt.radius`` rows and columns see OpenCV's own border and are meant to
    be discarded (the caller extended the plane for that).
    """
    if filt.separable is not None:
        col, row = filt.separable
        out = cv2.sepFilter2D(plane, cv2.CV_32F, row, col, dst=out)
    else:
        out = cv2.filter2D(plane, cv2.CV_32F, filt.kernel, dst=out)
    return apply_energy(out, energy, out=out)


def energy_stack(planes: dict[str, np.ndarray], fs: FeatureSet, energy: Energy) -> np.ndarray:
    """Energies of every filter of ``fs`` on extended planes, shape (Hp, Wp, F), float32."""
    shape = planes["Y"].shape
    stack = np.empty(shape + (len(fs.filters),), dtype=np.float32)
    for i, filt in enumerate(fs.bank):
        stack[..., i] = filter_energy(planes[filt.channel], filt, energy)
    return stack


def pyramid(channels: np.ndarray, levels: tuple[int, ...]) -> dict[int, np.ndarray]:
    """Downscaled copies at each level (repeated cv2.pyrDown, 8-bit), shape (Hl, Wl, C).

    Level l has ceil(H / 2**l) x ceil(W / 2**l) pixels, so pixel (v, u) of the image lies in
    pixel (v >> l, u >> l) of level l.
    """
    out: dict[int, np.ndarray] = {}
    current, level = channels, 0
    for target in sorted(levels):
        while level < target:
            current = cv2.pyrDown(current).reshape(
                (current.shape[0] + 1) // 2, (current.shape[1] + 1) // 2, channels.shape[2]
            )
            level += 1
        out[target] = current
    return out


def scale_planes(channels: np.ndarray, fs: FeatureSet) -> dict[int, dict[str, np.ndarray]]:
    """Each downscaled copy's channels extended by the filter radius, by level."""
    return {
        level: extended_planes(small, fs.filter_radius)
        for level, small in pyramid(channels, fs.scales).items()
    }


def scale_energies(channels: np.ndarray, fs: FeatureSet, energy: Energy) -> dict[int, np.ndarray]:
    """Energies on each downscaled copy, by level, shape (Hl, Wl, F) (border rule applied)."""
    pad = fs.filter_radius
    out = {}
    for level, planes in scale_planes(channels, fs).items():
        stack = energy_stack(planes, fs, energy)
        out[level] = stack[pad : stack.shape[0] - pad, pad : stack.shape[1] - pad]
    return out


def energy_maps(
    channels: np.ndarray, fs: FeatureSet, energy: Energy
) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """Every energy map a feature of ``fs`` reads.

    Returns:
        The window energies on the extended image, shape (H + 2 pad, W + 2 pad, F), and the
        scale energies by level, shape (Hl, Wl, F).
    """
    stack = energy_stack(extended_planes(channels, fs.pad), fs, energy)
    return stack, scale_energies(channels, fs, energy)
