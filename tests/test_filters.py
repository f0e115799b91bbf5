"""Tests of the filter bank (grasp_sim.vision.filters)."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_sim.exceptions import UnknownNameError
from grasp_sim.vision import EDGE_FILTERS, FILTERS, GROUPS, PAPER_FILTERS, SAXENA_FILTERS
from grasp_sim.vision.filters import Energy, apply_energy, filter_response, get_energy, get_filter

ATOL = 1e-6  # float32 responses of values in [0, 1]
EDGE_SIZE = 41  # side of the synthetic step-edge images [px]
EDGE_SUPERSAMPLE = 8  # sub-pixel samples per side when drawing an anti-aliased edge


def _step_edge(angle_deg: float) -> np.ndarray:
    """An anti-aliased step edge through the centre whose bright side lies along angle_deg.

    The angle is the edge normal, counter-clockwise from +u with v pointing up (the usual
    maths convention on an image whose rows grow downwards).
    """
    n = EDGE_SIZE * EDGE_SUPERSAMPLE
    coords = (np.arange(n) + 0.5) / EDGE_SUPERSAMPLE - EDGE_SIZE / 2
    u, v = np.meshgrid(coords, coords)
    a = np.deg2rad(angle_deg)
    bright = (u * np.cos(a) - v * np.sin(a)) > 0
    return bright.reshape(EDGE_SIZE, EDGE_SUPERSAMPLE, EDGE_SIZE, EDGE_SUPERSAMPLE).mean(
        axis=(1, 3)
    )


def test_paper_filters_are_the_twenty_of_section_iii():
    """The paper's bank has 6 edge, 9 Laws, 4 Sobel and 1 Laplacian filter, in that order."""
    groups = [FILTERS[n].group for n in PAPER_FILTERS]
    assert groups == ["edge"] * 6 + ["laws"] * 9 + ["sobel"] * 4 + ["laplacian"]
    assert all(FILTERS[n].channel == "Y" for n in PAPER_FILTERS)


def test_saxena_filters_are_edges_laws_and_two_colour_averages():
    """Saxena's 17 filters: the 15 on Y plus L3ᵀL3 on Cb and on Cr."""
    assert len(SAXENA_FILTERS) == 17
    assert SAXENA_FILTERS[:15] == PAPER_FILTERS[:15]
    assert [FILTERS[n].channel for n in SAXENA_FILTERS[15:]] == ["Cb", "Cr"]
    np.testing.assert_array_equal(FILTERS["cb_l3l3"].kernel, FILTERS["laws_l3l3"].kernel)


def test_every_filter_has_a_known_group_and_odd_square_kernel():
    """Names are unique, groups are the documented ones, kernels are odd squares."""
    for name, filt in FILTERS.items():
        assert filt.name == name
        assert filt.group in GROUPS
        assert filt.kernel.shape == (filt.size, filt.size) and filt.size % 2 == 1
        if filt.separable is not None:
            col, row = filt.separable
            np.testing.assert_allclose(np.outer(col, row), filt.kernel, atol=ATOL)


@pytest.mark.parametrize("name", list(FILTERS))
def test_impulse_response_is_the_rotated_kernel(name):
    """Correlating a single bright pixel returns the kernel turned by 180 degrees."""
    filt = FILTERS[name]
    image = np.zeros((11, 11), dtype=np.float32)
    image[5, 5] = 1.0
    response = filter_response(image, filt)
    r = filt.radius
    np.testing.assert_allclose(
        response[5 - r : 6 + r, 5 - r : 6 + r], filt.kernel[::-1, ::-1], atol=ATOL
    )


def test_nb0_on_a_vertical_step_by_hand():
    """NB0 on a 0|1 step: 5 rows of (100 + 100) / 2000 beside the edge, 0.25 one further."""
    image = np.zeros((9, 9), dtype=np.float32)
    image[:, 4:] = 1.0
    response = filter_response(image, get_filter("nb0"))[4]
    np.testing.assert_allclose(
        response[[1, 2, 3, 4, 5, 6, 7]], [0, 0.25, 0.5, 0.5, 0.25, 0, 0], atol=ATOL
    )


def test_laws_masks_on_a_constant_and_a_ramp_by_hand():
    """L3L3 of 1 is 16/25.6; zero-sum masks give 0; L3E3 of a unit ramp is 4*2/25.6."""
    ones = np.ones((7, 7), dtype=np.float32)
    ramp = np.tile(np.arange(7, dtype=np.float32), (7, 1))
    assert filter_response(ones, get_filter("laws_l3l3"))[3, 3] == pytest.approx(16 / 25.6)
    for name in ("laws_e3e3", "laws_s3s3", "laws_l3e3", "laws_s3l3"):
        assert filter_response(ones, get_filter(name))[3, 3] == pytest.approx(0.0, abs=ATOL)
    assert filter_response(ramp, get_filter("laws_l3e3"))[3, 3] == pytest.approx(8 / 25.6)
    assert filter_response(ramp, get_filter("laws_e3l3"))[3, 3] == pytest.approx(0.0, abs=ATOL)


def test_sobel_and_laplacian_on_polynomials_by_hand():
    """First-order Sobel sees a ramp's slope, second-order and Laplacian a parabola's 2."""
    u = np.tile(np.arange(11, dtype=np.float32), (11, 1))
    for size in (5, 7):
        first, second = get_filter(f"sobel{size}_1"), get_filter(f"sobel{size}_2")
        # L1-normalised kernels: slope * sum_j(deriv_j * j) * sum(smooth) / L1.
        deriv = first.kernel.sum(axis=0)
        expected = float(np.dot(deriv, np.arange(size) - size // 2))
        assert filter_response(u, first)[5, 5] == pytest.approx(expected, rel=1e-5)
        assert filter_response(u, second)[5, 5] == pytest.approx(0.0, abs=1e-5)
        expected2 = float(np.dot(second.kernel.sum(axis=0), (np.arange(size) - size // 2) ** 2))
        assert filter_response(u**2 / 10, second)[5, 5] == pytest.approx(expected2 / 10, rel=1e-4)
    assert filter_response(u**2, get_filter("laplacian"))[5, 5] == pytest.approx(2 / 8)


def test_nevatia_babu_masks_are_related_by_transposes_and_mirrors():
    """NB60 = -NB30ᵀ, NB90 = -NB0ᵀ, NB120 and NB150 mirror NB60 and NB30 left-right."""
    k = {n: FILTERS[n].kernel for n in EDGE_FILTERS}
    np.testing.assert_array_equal(k["nb60"], -k["nb30"].T)
    np.testing.assert_array_equal(k["nb90"], -k["nb0"].T)
    np.testing.assert_array_equal(k["nb120"], k["nb60"][:, ::-1])
    np.testing.assert_array_equal(k["nb150"], k["nb30"][:, ::-1])


@pytest.mark.parametrize("angle", [0, 30, 60, 90, 120, 150])
def test_nevatia_babu_masks_are_thirty_degrees_apart(angle):
    """A step edge at each multiple of 30° excites its own mask most, with positive sign."""
    image = _step_edge(angle).astype(np.float32)
    c = EDGE_SIZE // 2
    responses = [filter_response(image, FILTERS[n])[c, c] for n in EDGE_FILTERS]
    assert EDGE_FILTERS[int(np.argmax(np.abs(responses)))] == f"nb{angle}"
    assert responses[EDGE_FILTERS.index(f"nb{angle}")] > 0


def test_energies_square_or_take_the_absolute_value():
    """Squared is the default reading of "energy"; absolute the alternative; in place works."""
    response = np.array([[-2.0, 0.5]], dtype=np.float32)
    np.testing.assert_array_equal(apply_energy(response.copy(), Energy.SQUARED), [[4.0, 0.25]])
    np.testing.assert_array_equal(apply_energy(response.copy(), Energy.ABSOLUTE), [[2.0, 0.5]])
    buf = response.copy()
    assert apply_energy(buf, get_energy("squared"), out=buf) is buf


def test_unknown_names_list_the_choices():
    """An unknown filter or energy raises UnknownNameError naming the valid ones."""
    with pytest.raises(UnknownNameError, match="nb30"):
        get_filter("nb45")
    with pytest.raises(UnknownNameError, match="squared"):
        get_energy("cubed")
