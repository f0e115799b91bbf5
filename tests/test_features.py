"""Tests of the feature sets and of the materialized and dense paths."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from grasp_sim.exceptions import ImageError, UnknownNameError
from grasp_sim.vision import (
    FEATURE_SETS,
    FILTERS,
    dense_logit_map,
    feature_filter_index,
    feature_names,
    feature_offsets,
    get_feature_set,
    materialize,
    materialized_logit_map,
)

LOGIT_ATOL = 1e-4  # dense vs materialized logits (issue 2)
FLOAT32_REL = 1e-6  # float32 rounding of a sum, relative to the sum of |terms|
FEATURE_RTOL = 1e-5  # float32 features against a float64 hand computation
FEATURE_ATOL = 1e-7
SHAPES = [(48, 64), (13, 11)]  # a small image and one with odd, tiny sides
EXPECTED_DIMS = {"saxena": 459, "full": 500, "hyp1": 150, "hyp2": 180, "hyp12": 54}


def _random_image(shape: tuple[int, int], seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, size=shape + (3,), dtype=np.uint8)


def _all_pixels(height: int, width: int) -> np.ndarray:
    v, u = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    return np.stack([v.ravel(), u.ravel()], axis=1)


def _hand_features(channels: np.ndarray, fs, v: int, u: int, energy: str) -> np.ndarray:
    """The window features of pixel (v, u) from first principles (numpy, float64)."""
    pad = fs.pad
    out = []
    ext = np.pad(channels.astype(np.float64) / 255.0, ((pad, pad), (pad, pad), (0, 0)), "reflect")
    for dv, du in fs.offsets():
        for name in fs.filters:
            filt = FILTERS[name]
            plane = ext[..., {"Y": 0, "Cb": 1, "Cr": 2}[filt.channel]]
            r, cv_, cu = filt.radius, v + pad + dv, u + pad + du
            patch = plane[cv_ - r : cv_ + r + 1, cu - r : cu + r + 1]
            response = float(np.sum(patch * filt.kernel))
            out.append(response**2 if energy == "squared" else abs(response))
    return np.array(out)


def _channels(image: np.ndarray, fs) -> np.ndarray:
    if fs.uses_color:
        return cv2.cvtColor(image, cv2.COLOR_RGB2YCrCb)[..., [0, 2, 1]]
    return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)[..., None]


@pytest.mark.parametrize("name", list(EXPECTED_DIMS))
def test_feature_set_dimensions(name):
    """saxena 459, full 500, hyp1 150, hyp2 180, hyp12 54."""
    fs = get_feature_set(name)
    assert fs.dim == EXPECTED_DIMS[name]
    assert len(feature_names(fs)) == fs.dim == len(set(feature_names(fs)))


def test_feature_sets_are_frozen_values():
    """A feature set cannot be changed after construction."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        FEATURE_SETS["full"].window = 3  # type: ignore[misc]


def test_unknown_feature_set_lists_the_known_ones():
    """get_feature_set('fulll') raises UnknownNameError listing every set."""
    with pytest.raises(UnknownNameError, match="full, hyp1, hyp12, hyp2, saxena"):
        get_feature_set("fulll")


def test_full_order_has_period_twenty():
    """For full, index = offset_index * 20 + filter_index, offsets in raster order."""
    fs = get_feature_set("full")
    index = feature_filter_index(fs)
    offsets = feature_offsets(fs)
    names = feature_names(fs)
    for i in range(fs.dim):
        assert index[i] == i % 20
        dv, du = divmod(i // 20, 5)
        assert tuple(offsets[i]) == (dv - 2, du - 2)
        assert names[i] == f"{fs.filters[i % 20]}[{dv - 2:+d},{du - 2:+d}]"


def test_saxena_order_appends_the_two_scales():
    """saxena: 425 window features, then 17 at 1/2 and 17 at 1/4 scale."""
    fs = get_feature_set("saxena")
    names = feature_names(fs)
    assert names[424] == "cr_l3l3[+2,+2]"
    assert names[425] == "nb0@1/2" and names[442] == "nb0@1/4" and names[-1] == "cr_l3l3@1/4"
    np.testing.assert_array_equal(feature_filter_index(fs)[425:], np.tile(np.arange(17), 2))


@pytest.mark.parametrize("energy", ["squared", "absolute"])
@pytest.mark.parametrize("name", list(FEATURE_SETS))
def test_materialized_features_match_a_hand_computation(name, energy):
    """Interior, edge and corner pixels: energies of reflect-101-padded patch responses."""
    fs = get_feature_set(name)
    image = _random_image((13, 11), seed=1)
    pixels = np.array([[6, 5], [0, 0], [12, 10], [0, 7], [9, 0]])
    x = materialize(image, fs, pixels, energy=energy)
    n_window = fs.window**2 * len(fs.filters)
    channels = _channels(image, fs)
    for row, (v, u) in zip(x, pixels, strict=True):
        expected = _hand_features(channels, fs, v, u, energy)
        np.testing.assert_allclose(row[:n_window], expected, rtol=FEATURE_RTOL, atol=FEATURE_ATOL)


def test_saxena_scale_features_read_the_downscaled_copies():
    """Scale feature of (v, u) at level l is the energy at (v >> l, u >> l) of pyrDown^l."""
    fs = get_feature_set("saxena")
    image = _random_image((24, 20), seed=2)
    pixels = np.array([[0, 0], [13, 7], [23, 19]])
    x = materialize(image, fs, pixels)
    small = _channels(image, fs)
    for i, level in enumerate(fs.scales):
        while small.shape[0] > (image.shape[0] + (1 << level) - 1) >> level:
            small = cv2.pyrDown(small)
        for row, (v, u) in zip(x, pixels, strict=True):
            at_pixel = get_feature_set("saxena")
            window1 = dataclasses.replace(at_pixel, window=1, scales=())
            expected = _hand_features(small, window1, v >> level, u >> level, "squared")
            start = 425 + 17 * i
            np.testing.assert_allclose(
                row[start : start + 17], expected, rtol=FEATURE_RTOL, atol=1e-7
            )


@pytest.mark.parametrize("energy", ["squared", "absolute"])
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("name", list(FEATURE_SETS))
def test_dense_and_materialized_logits_agree(name, shape, energy):
    """bias + x·theta from the vectors equals the dense map at every pixel, borders too."""
    fs = get_feature_set(name)
    rng = np.random.default_rng(3)
    image = _random_image(shape, seed=4)
    theta = rng.normal(size=fs.dim)
    bias = float(rng.normal())
    x = materialize(image, fs, _all_pixels(*shape), energy=energy).astype(np.float64)
    reference = (x @ theta + bias).reshape(shape)
    dense = dense_logit_map(image, fs, theta, bias, energy=energy)
    assert dense.shape == shape and dense.dtype == np.float32
    np.testing.assert_allclose(dense, reference, atol=LOGIT_ATOL, rtol=0)
    chunked = materialized_logit_map(image, fs, theta, bias, energy=energy, rows_per_chunk=5)
    np.testing.assert_allclose(chunked, reference, atol=LOGIT_ATOL, rtol=0)


@pytest.mark.parametrize("energy", ["squared", "absolute"])
@pytest.mark.parametrize("window", [1, 7])
def test_dense_agrees_for_other_windows(window, energy):
    """Windows other than 3 and 5 (the general compiled step) agree with the vectors too."""
    fs = dataclasses.replace(get_feature_set("full"), name=f"full{window}", window=window)
    rng = np.random.default_rng(10)
    image = _random_image((23, 31), seed=11)
    theta = rng.normal(size=fs.dim)
    x = materialize(image, fs, _all_pixels(23, 31), energy=energy).astype(np.float64)
    reference = (x @ theta + 0.5).reshape(23, 31)
    dense = dense_logit_map(image, fs, theta, 0.5, energy=energy)
    np.testing.assert_allclose(dense, reference, atol=LOGIT_ATOL, rtol=0)


@pytest.mark.parametrize("seed", range(6))
def test_dense_agrees_for_filter_subsets(seed):
    """Random subsets of the paper's filters (as the timing sweep builds) plan other passes
    (which filters share a first pass, which second pass the window step does): same logits."""
    from grasp_sim.vision import PAPER_FILTERS, FeatureSet

    rng = np.random.default_rng(20 + seed)
    chosen = sorted(rng.choice(len(PAPER_FILTERS), size=int(rng.integers(2, 12)), replace=False))
    fs = FeatureSet(f"subset{seed}", tuple(PAPER_FILTERS[i] for i in chosen), (3, 5)[seed % 2])
    image = _random_image((29, 37), seed=30 + seed)
    theta = rng.normal(size=fs.dim)
    x = materialize(image, fs, _all_pixels(29, 37)).astype(np.float64)
    reference = (x @ theta - 0.25).reshape(29, 37)
    np.testing.assert_allclose(
        dense_logit_map(image, fs, theta, -0.25), reference, atol=LOGIT_ATOL, rtol=0
    )


def test_dense_agrees_at_640x480():
    """One full-size check of the strip-wise dense path on the full set."""
    fs = get_feature_set("full")
    image = _random_image((480, 640), seed=5)
    theta = np.random.default_rng(6).normal(size=fs.dim)
    pixels = np.array([[0, 0], [479, 639], [0, 639], [119, 300], [120, 300], [240, 1], [478, 5]])
    reference = materialize(image, fs, pixels).astype(np.float64) @ theta
    dense = dense_logit_map(image, fs, theta, 0.0)
    np.testing.assert_allclose(dense[pixels[:, 0], pixels[:, 1]], reference, atol=LOGIT_ATOL)


@pytest.mark.parametrize("name", list(FEATURE_SETS))
def test_images_smaller_than_the_filters_are_refused(name):
    """An image with a side below the set's largest filter or window raises ImageError."""
    fs = get_feature_set(name)
    image = _random_image((fs.min_side - 1, 20), seed=7)
    with pytest.raises(ImageError, match="smaller than"):
        dense_logit_map(image, fs, np.zeros(fs.dim), 0.0)
    dense_logit_map(_random_image((fs.min_side, fs.min_side), seed=7), fs, np.zeros(fs.dim), 0.0)


def test_materialize_rejects_pixels_outside_the_image():
    """Pixel rows of (v, u) must lie inside the image."""
    image = _random_image((10, 12), seed=8)
    with pytest.raises(ValueError, match="outside"):
        materialize(image, "hyp12", np.array([[10, 0]]))


def test_dense_matches_materialized_for_fitted_weights():
    """A fitted model (weights spanning many magnitudes) gives the same logits both ways."""
    from grasp_sim.vision import fit, sample_pixels
    from grasp_sim.vision.bench import synthetic_scene

    rng = np.random.default_rng(9)
    xs, ys = [], []
    for _ in range(4):
        image, mask = synthetic_scene(rng, (64, 48))
        pixels, labels = sample_pixels(mask, 600, rng)
        xs.append(materialize(image, "full", pixels))
        ys.append(labels)
    model = fit(np.concatenate(xs), np.concatenate(ys), "full", rng=rng)
    image, _ = synthetic_scene(rng, (64, 48))
    x = materialize(image, "full", _all_pixels(48, 64)).astype(np.float64)
    reference = (x @ model.theta + model.bias).reshape(48, 64)
    # float32 sums: the error scales with sum |theta_i x_i|, which a fit on few pixels makes
    # large (opposite weights on nearly equal features), not with the logit itself.
    scale = (np.abs(x * model.theta).sum(axis=1)).reshape(48, 64)
    error = np.abs(model.logit_map(image) - reference)
    assert np.all(error <= LOGIT_ATOL + FLOAT32_REL * scale)


def test_a_nan_weight_gives_nan_logits_both_ways():
    """No fast-math 'finite only' assumption: a NaN weight poisons every logit, as in x·theta."""
    image = _random_image((20, 24), seed=40)
    theta = np.zeros(get_feature_set("full").dim)
    theta[7] = np.nan
    assert np.isnan(dense_logit_map(image, "full", theta, 0.0)).all()
    assert np.isnan(materialized_logit_map(image, "full", theta, 0.0)).all()


@pytest.mark.parametrize("name", ["full", "saxena"])
@pytest.mark.parametrize("width", [64, 641])
def test_window_step_rows_start_on_cache_lines(name, width):
    """The rows the window steps sweep (scratch rings, responses read in place or by an
    in-step column pass, and the output map) start on 64-byte lines: a 512-bit load that
    straddles two lines costs two."""
    from grasp_sim.vision import _window
    from grasp_sim.vision.filters import get_energy
    from grasp_sim.vision.workspace import aligned_empty, get_workspace

    fs = get_feature_set(name)
    workspace = get_workspace(fs, 50, width, get_energy("squared"))
    for buffer in (workspace.ring, workspace.columns, workspace.row, *workspace.pool.buffers):
        assert buffer.ctypes.data % 64 == 0
        assert all(stride % 64 == 0 for stride in buffer.strides[:-1])
    checked = 0
    for args in workspace.out_args:
        (a, ar, ac, mode), (b, br, bc) = args[1:5], args[7:10]
        starts = [(a, ar, ac)] if mode != _window.ROWS else []
        starts += [(b, br, bc)] if args[0] in (_window.PAIR_SQUARE, _window.PAIR_ABS) else []
        for buffer, row, column in starts:
            assert (buffer.ctypes.data + row * buffer.strides[0] + 4 * column) % 64 == 0
            checked += 1
    assert checked >= len(workspace.steps) // 2
    assert aligned_empty((480, width)).ctypes.data % 64 == 0


@pytest.mark.parametrize(
    "shape", [(1, 3), (1, 5), (1, 7), (1, 9), (3, 1), (5, 1), (7, 1), (9, 1), (3, 3), (3, 5),
              (5, 3), (5, 5), (7, 3), (3, 7)],
)  # fmt: skip
def test_compiled_passes_match_opencv_on_the_valid_region(shape):
    """The dense path's 1-D and 2-D passes equal cv2.filter2D wherever the kernel stays
    inside the source, and write nothing outside that region."""
    from grasp_sim.vision import _window

    rng = np.random.default_rng(sum(shape))
    src = rng.random((23, 41), dtype=np.float32)
    kernel = rng.normal(size=shape).astype(np.float32)
    reference = cv2.filter2D(src, cv2.CV_32F, kernel)
    (kv, kh), dst = (shape[0] // 2, shape[1] // 2), np.full_like(src, np.nan)
    place = (dst, kv, kh, 23 - 2 * kv, 41 - 2 * kh)
    if min(shape) > 1:
        _window.plane_pass(src, 0, 0, kernel, *place)
    else:
        taps = np.zeros(9, dtype=np.float32)
        taps[: kernel.size] = kernel.ravel()
        mode = _window.ROWS if shape[0] == 1 else _window.COLUMNS
        _window.line_pass(src, 0, 0, mode, taps, kernel.size, *place)
    valid = (slice(kv, 23 - kv), slice(kh, 41 - kh))
    np.testing.assert_allclose(dst[valid], reference[valid], rtol=1e-5, atol=1e-6)
    outside = np.ones(src.shape, dtype=bool)
    outside[valid] = False
    assert np.isnan(dst[outside]).all()


def test_workspaces_of_a_figure4_sweep_stay_cached():
    """The 27 feature sets of Figure 4's timing sweep all keep their workspace, so a timed
    dense map does not include building one."""
    from grasp_sim.analysis.timing import TimingSettings
    from grasp_sim.vision.filters import get_energy
    from grasp_sim.vision.workspace import get_workspace

    settings = TimingSettings()
    n_sets = len(FEATURE_SETS) + len(settings.sweep_filters) * len(settings.sweep_windows)
    sets = [get_feature_set(name) for name in FEATURE_SETS]
    sets += [
        dataclasses.replace(sets[1], name=f"sweep{i}", window=3 + 2 * (i % 2))
        for i in range(n_sets - len(sets))
    ]
    energy = get_energy("squared")
    first = [get_workspace(fs, 16, 20, energy) for fs in sets]
    assert all(get_workspace(fs, 16, 20, energy) is ws for fs, ws in zip(sets, first, strict=True))


def test_the_locked_warm_up_compiles_every_signature_the_dense_path_calls():
    """After ``ensure_compiled`` (run under a lock file, since numba's disk cache is unsafe
    for processes compiling different signatures at once) no dense map of any set, energy
    or size compiles another kernel signature. In a fresh process, so that no earlier test
    has compiled one already."""
    import subprocess
    import sys

    code = """
import numpy as np
from grasp_sim.vision import FEATURE_SETS, _window, dense_logit_map, get_feature_set
_window.ensure_compiled()
kernels = (_window.window_step, _window.line_pass, _window.plane_pass, _window._pass_row)
before = [set(k.signatures) for k in kernels]
for shape in [(48, 64), (13, 11)]:
    image = np.random.default_rng(0).integers(0, 256, size=shape + (3,), dtype=np.uint8)
    for name in FEATURE_SETS:
        for energy in ("squared", "absolute"):
            dense_logit_map(image, name, np.ones(get_feature_set(name).dim), 0.0, energy=energy)
print([sorted(map(str, set(k.signatures) - b)) for k, b in zip(kernels, before)])
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == "[[], [], [], []]"
