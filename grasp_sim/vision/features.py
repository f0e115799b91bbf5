"""Feature sets and the two ways to compute them: materialized vectors and dense logits.

The feature of pixel p for filter f at window offset o is the energy of f's response at p + o.
Channels: the 8-bit Y of YCbCr (OpenCV's RGB2GRAY), or Y, Cb, Cr (RGB2YCrCb) for sets with
colour filters, each scaled to [0, 1].

Order of a feature vector (so that the paper's Figure 2 shows its period-20 pattern): the
filters vary fastest, then the window offsets in raster order (row offset dv from -r to r,
then column offset du from -r to r)::

    index = offset_index * len(fs.filters) + filter_index,  offset_index = (dv + r) * w + (du + r)

``saxena`` appends, after its 17 x 25 window features, the 17 energies at the pixel in each of
its downscaled copies (level 1 = half size, level 2 = quarter size, repeated cv2.pyrDown of
the 8-bit channels, ceil(H / 2**l) x ceil(W / 2**l) pixels):
``index = 425 + scale_index * 17 + filter_index``; pixel (v, u) reads level l at
(v >> l, u >> l).

Border rule ("pad once"): each channel is extended by OpenCV's reflect-101
(``dcb|abcd|cba``) by ``fs.pad`` = largest filter radius + window radius; responses and
energies are computed on the extended image, and a window that leaves the image reads the
energies there. So every pixel of the image, borders included, has a full feature vector.
The downscaled copies follow the same rule with the filter radius alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from grasp_sim.exceptions import ImageError, UnknownNameError
from grasp_sim.vision.filters import (
    DEFAULT_ENERGY,
    EDGE_FILTERS,
    FILTERS,
    PAPER_FILTERS,
    SAXENA_FILTERS,
    Energy,
    Filter,
    apply_energy,
    get_energy,
)
from grasp_sim.vision.image import check_image, luma8, to_unit, ycbcr8

_CHANNEL_INDEX = {"Y": 0, "Cb": 1, "Cr": 2}


@dataclass(frozen=True)
class FeatureSet:
    """A named choice of filters and window: the layout of one feature vector.

    Attributes:
        name: Stable name (``saxena``, ``full``, ``hyp1``, ``hyp2``, ``hyp12``).
        filters: Names of the filters, in vector order.
        window: Side of the square window of pixels around p [px], odd.
        scales: Pyramid levels (1 = half size, 2 = quarter size) whose energies at the pixel
            are appended after the window features.
        description: One line for listings.
    """

    name: str
    filters: tuple[str, ...]
    window: int
    scales: tuple[int, ...] = ()
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if self.window < 1 or self.window % 2 == 0:
            raise ValueError(f"window must be odd and positive, got {self.window}")
        unknown = [f for f in self.filters if f not in FILTERS]
        if unknown:
            raise UnknownNameError("filter", unknown[0], FILTERS)

    @property
    def dim(self) -> int:
        """Length of the feature vector."""
        return len(self.filters) * (self.window**2 + len(self.scales))

    @property
    def radius(self) -> int:
        """Window radius [px]."""
        return self.window // 2

    @property
    def bank(self) -> tuple[Filter, ...]:
        """The Filter objects, in vector order."""
        return tuple(FILTERS[f] for f in self.filters)

    @property
    def filter_radius(self) -> int:
        """Largest filter radius [px]."""
        return max(f.radius for f in self.bank)

    @property
    def pad(self) -> int:
        """Reflect-101 extension of each channel [px] (the border rule)."""
        return self.filter_radius + self.radius

    @property
    def min_side(self) -> int:
        """Shortest image side accepted [px]: the largest filter or the window."""
        return max(self.window, 2 * self.filter_radius + 1)

    @property
    def uses_color(self) -> bool:
        """Whether any filter reads Cb or Cr."""
        return any(f.channel != "Y" for f in self.bank)

    def offsets(self) -> np.ndarray:
        """Window offsets (dv, du) in vector order, shape (window**2, 2), int."""
        r = np.arange(-self.radius, self.radius + 1)
        dv, du = np.meshgrid(r, r, indexing="ij")
        return np.stack([dv.ravel(), du.ravel()], axis=1)


FEATURE_SETS: dict[str, FeatureSet] = {
    fs.name: fs
    for fs in (
        FeatureSet("saxena", SAXENA_FILTERS, 5, (1, 2), "Saxena et al.: 17 filters, 5x5, 2 scales"),
        FeatureSet("full", PAPER_FILTERS, 5, (), "the paper's 20 filters on Y, 5x5 window"),
        FeatureSet("hyp1", EDGE_FILTERS, 5, (), "hypothesis 1: the 6 edge filters, 5x5 window"),
        FeatureSet("hyp2", PAPER_FILTERS, 3, (), "hypothesis 2: the 20 filters, 3x3 window"),
        FeatureSet("hyp12", EDGE_FILTERS, 3, (), "hypotheses 1+2: the 6 edge filters, 3x3"),
    )
}
"""The five feature sets of the paper, by name."""


def get_feature_set(name: str | FeatureSet) -> FeatureSet:
    """Returns the feature set named ``name`` (UnknownNameError otherwise)."""
    if isinstance(name, FeatureSet):
        return name
    try:
        return FEATURE_SETS[name]
    except KeyError:
        raise UnknownNameError("feature set", name, FEATURE_SETS) from None


def feature_names(fs: FeatureSet) -> list[str]:
    """Names of the features in vector order, e.g. ``nb30[-2,+1]`` or ``cb_l3l3@1/4``."""
    names = [f"{f}[{dv:+d},{du:+d}]" for dv, du in fs.offsets() for f in fs.filters]
    names += [f"{f}@1/{2**level}" for level in fs.scales for f in fs.filters]
    return names


def feature_filter_index(fs: FeatureSet) -> np.ndarray:
    """Index into ``fs.filters`` of every feature, shape (D,), int."""
    per_block = np.arange(len(fs.filters))
    return np.tile(per_block, fs.window**2 + len(fs.scales))


def feature_offsets(fs: FeatureSet) -> np.ndarray:
    """Window offset (dv, du) of every feature, shape (D, 2), int; (0, 0) for scale features."""
    window = np.repeat(fs.offsets(), len(fs.filters), axis=0)
    scales = np.zeros((len(fs.filters) * len(fs.scales), 2), dtype=window.dtype)
    return np.concatenate([window, scales])


def prepare_image(image: object, fs: FeatureSet) -> np.ndarray:
    """Checks an image for ``fs``; returns it as uint8 RGB (ImageError if unusable)."""
    image = check_image(image)
    height, width = image.shape[:2]
    if min(height, width) < fs.min_side:
        raise ImageError(
            f"image {width}x{height} is smaller than the {fs.min_side}x{fs.min_side} "
            f"filters and window of feature set {fs.name!r}"
        )
    return image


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


def _gather(
    maps: tuple[np.ndarray, dict[int, np.ndarray]], fs: FeatureSet, v: np.ndarray, u: np.ndarray
) -> np.ndarray:
    """Feature vectors of pixels (v, u) read from precomputed energy maps, (N, D) float32."""
    stack, scales = maps
    n_filters, n_window = len(fs.filters), fs.window**2 * len(fs.filters)
    out = np.empty((len(v), fs.dim), dtype=np.float32)
    offsets = fs.offsets()
    rows = v[:, None] + (fs.pad + offsets[:, 0])[None, :]
    cols = u[:, None] + (fs.pad + offsets[:, 1])[None, :]
    out[:, :n_window] = stack[rows, cols].reshape(len(v), n_window)
    for i, (level, small) in enumerate(scales.items()):
        start = n_window + i * n_filters
        out[:, start : start + n_filters] = small[v >> level, u >> level]
    return out


def materialize(
    image: np.ndarray,
    fs: FeatureSet | str,
    pixels: np.ndarray,
    *,
    energy: Energy | str = DEFAULT_ENERGY,
) -> np.ndarray:
    """Feature vectors of chosen pixels (training data and the reference path).

    Args:
        image: RGB image, shape (H, W, 3), uint8 (see check_image).
        fs: Feature set or its name.
        pixels: Pixel coordinates, rows of (v, u) = (row, column), shape (N, 2), int.
        energy: Energy of the filter responses.

    Returns:
        Features in the documented order, shape (N, fs.dim), float32.
    """
    fs, energy = get_feature_set(fs), get_energy(energy)
    image = prepare_image(image, fs)
    pixels = np.asarray(pixels)
    height, width = image.shape[:2]
    if pixels.ndim != 2 or pixels.shape[1] != 2 or pixels.dtype.kind not in "iu":
        raise ValueError(f"pixels must be an (N, 2) int array of (v, u), got {pixels.shape}")
    v, u = pixels[:, 0].astype(np.intp), pixels[:, 1].astype(np.intp)
    if len(pixels) and (v.min() < 0 or u.min() < 0 or v.max() >= height or u.max() >= width):
        raise ValueError(f"pixels outside the {width}x{height} image")
    return _gather(energy_maps(channels8(image, fs), fs, energy), fs, v, u)


def materialized_logit_map(
    image: np.ndarray,
    fs: FeatureSet | str,
    theta: np.ndarray,
    bias: float,
    *,
    energy: Energy | str = DEFAULT_ENERGY,
    rows_per_chunk: int = 16,
) -> np.ndarray:
    """Logit of every pixel by building every feature vector (the slow reference).

    Args:
        image: RGB image, shape (H, W, 3), uint8.
        fs: Feature set or its name.
        theta: Weights, shape (fs.dim,).
        bias: Intercept.
        energy: Energy of the filter responses.
        rows_per_chunk: Image rows whose vectors are held at once (bounds memory).

    Returns:
        x·theta + bias per pixel, shape (H, W), float32.
    """
    fs, energy = get_feature_set(fs), get_energy(energy)
    image = prepare_image(image, fs)
    height, width = image.shape[:2]
    maps = energy_maps(channels8(image, fs), fs, energy)
    theta = np.asarray(theta, dtype=np.float32)
    out = np.empty((height, width), dtype=np.float32)
    cols = np.arange(width)
    for start in range(0, height, rows_per_chunk):
        rows = np.arange(start, min(start + rows_per_chunk, height))
        v = np.repeat(rows, width)
        u = np.tile(cols, len(rows))
        x = _gather(maps, fs, v, u)
        out[rows] = (x @ theta + np.float32(bias)).reshape(len(rows), width)
    return out
