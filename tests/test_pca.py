"""Tests of the PCA eigen-spectrum and loading analysis on features with planted structure."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_sim.analysis.pca import (
    eigen_spectrum,
    filter_r2,
    loading_summary,
    normalized_eigenvector,
)

N_FILTERS = 20
WINDOW = 5
N_SAMPLES = 3000
NOISE = 1e-3
CHOSEN = (2, 5, 7, 11, 13, 17)
RATIO_TOL = 0.02
NAMES = tuple(f"f{i}" for i in range(N_FILTERS))
GROUPS = tuple("edge" if i in CHOSEN else "other" for i in range(N_FILTERS))


def _layout() -> tuple[np.ndarray, np.ndarray]:
    """Filter index and window offset of each feature, filters fastest (period 20)."""
    r = WINDOW // 2
    offsets = [(dv, du) for dv in range(-r, r + 1) for du in range(-r, r + 1)]
    filter_index = np.tile(np.arange(N_FILTERS), len(offsets))
    window_offset = np.repeat(np.array(offsets), N_FILTERS, axis=0)
    return filter_index, window_offset


def _planted(filter_scale: np.ndarray, centre: float, ring: float, seed: int = 0) -> np.ndarray:
    """Features driven by one latent factor, scaled per filter and per window ring."""
    rng = np.random.default_rng(seed)
    filter_index, window_offset = _layout()
    ring_of = np.max(np.abs(window_offset), axis=1)
    pattern = filter_scale[filter_index] * np.where(ring_of <= 1, centre, ring)
    z = rng.normal(size=(N_SAMPLES, 1))
    return z * pattern + NOISE * rng.normal(size=(N_SAMPLES, pattern.size))


@pytest.mark.parametrize("rank", [1, 4, 9])
def test_low_rank_features_need_rank_eigenvectors(rank: int):
    """Features spanning `rank` equal-variance directions need exactly `rank` for 99%."""
    rng = np.random.default_rng(rank)
    d = N_FILTERS * WINDOW**2
    basis, _ = np.linalg.qr(rng.normal(size=(d, rank)))
    x = rng.normal(size=(N_SAMPLES, rank)) @ basis.T + NOISE * rng.normal(size=(N_SAMPLES, d))
    spectrum = eigen_spectrum(x)
    assert spectrum.n_energy == rank
    assert spectrum.normalized[0] == 1.0
    assert np.all(np.diff(spectrum.eigenvalues) <= 0)


def test_chosen_filters_dominate_the_loadings():
    """Energy planted in six filters makes exactly those six the dominant ones."""
    scale = np.full(N_FILTERS, 0.05)
    scale[list(CHOSEN)] = 1.0
    spectrum = eigen_spectrum(_planted(scale, 1.0, 1.0))
    summary = loading_summary(spectrum, *_layout(), NAMES, GROUPS)
    assert set(summary.dominant) == {NAMES[i] for i in CHOSEN}
    assert summary.group_loading()["edge"] > 0.95
    assert set(summary.negligible) == set(NAMES) - set(summary.dominant)
    assert summary.filter_loading.sum() == pytest.approx(1.0)


@pytest.mark.parametrize(("centre", "ring"), [(1.0, 0.3), (1.0, 1.0), (0.5, 1.0)])
def test_window_centre_weighting_shows(centre: float, ring: float):
    """The ring-to-centre per-pixel loading equals the planted (ring/centre)^2."""
    spectrum = eigen_spectrum(_planted(np.ones(N_FILTERS), centre, ring))
    summary = loading_summary(spectrum, *_layout(), NAMES, GROUPS)
    assert summary.edge_to_centre == pytest.approx((ring / centre) ** 2, abs=RATIO_TOL)
    assert summary.position_loading.shape == (WINDOW, WINDOW)
    assert summary.position_loading.sum() == pytest.approx(1.0)


def test_first_eigenvector_shows_the_filter_period():
    """A per-filter pattern repeated over the window gives R^2 near 1, noise near 0."""
    rng = np.random.default_rng(3)
    scale = rng.uniform(0.1, 1.0, N_FILTERS)
    spectrum = eigen_spectrum(_planted(scale, 1.0, 1.0))
    filter_index, _ = _layout()
    assert filter_r2(spectrum.components[0], filter_index) > 0.99
    assert filter_r2(rng.normal(size=filter_index.size), filter_index) < 0.2
    normalized = normalized_eigenvector(spectrum.components[0])
    assert normalized.max() == 1.0
    assert np.abs(normalized).max() == 1.0


def test_standardizing_removes_scale_dominance():
    """One huge-scale independent feature holds the first eigenvector unless standardized."""
    rng = np.random.default_rng(4)
    x = rng.normal(size=(N_SAMPLES, 50))
    x[:, :40] += 3.0 * rng.normal(size=(N_SAMPLES, 1))  # 40 correlated features
    x[:, 49] *= 100.0
    raw = eigen_spectrum(x)
    scaled = eigen_spectrum(x, standardize=True)
    assert np.argmax(np.abs(raw.components[0])) == 49
    assert np.argmax(np.abs(scaled.components[0])) < 40
