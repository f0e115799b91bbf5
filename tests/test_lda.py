"""Tests of the LDA / logistic-regression comparison on synthetic labelled features."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_sim.analysis.lda import Confusion, compare_linear
from grasp_sim.analysis.paper import LDA_CONFUSION

N_PER_CLASS = 600
DIM = 10


def _blobs(separation: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two unit Gaussian classes `separation` apart along one fixed direction."""
    direction = np.random.default_rng(0).normal(size=DIM)
    direction /= np.linalg.norm(direction)
    x = np.random.default_rng(seed).normal(size=(2 * N_PER_CLASS, DIM))
    y = np.repeat([0, 1], N_PER_CLASS)
    x[y == 1] += separation * direction
    return x, y


def test_separable_classes_give_a_diagonal_confusion_matrix():
    """Classes 12 sigma apart are classified without error by both methods."""
    x, y = _blobs(12.0, 1)
    xt, yt = _blobs(12.0, 2)
    result = compare_linear(x, y, xt, yt)
    for confusion in (result.lda, result.logistic):
        assert confusion.matrix.tolist() == [[N_PER_CLASS, 0], [0, N_PER_CLASS]]
        assert confusion.accuracy == 1.0


def test_overlapping_classes_give_known_error_rates():
    """Classes 2 sigma apart give about Phi(-1) = 15.9% errors each way."""
    x, y = _blobs(2.0, 1)
    xt, yt = _blobs(2.0, 2)
    result = compare_linear(x, y, xt, yt)
    assert result.lda.total == 2 * N_PER_CLASS
    assert result.lda.false_positive_rate == pytest.approx(0.159, abs=0.05)
    assert result.lda.false_negative_rate == pytest.approx(0.159, abs=0.05)
    assert result.logistic.accuracy == pytest.approx(result.lda.accuracy, abs=0.03)


def test_confusion_rates_match_the_papers_reading():
    """The paper's matrix gives its quoted 13% false positives among bad points."""
    paper = Confusion(LDA_CONFUSION, "paper")
    assert paper.total == 330035
    assert paper.false_positive_rate == pytest.approx(0.13, abs=0.005)


def test_single_class_training_is_refused():
    """Training labels of one class only are a ValueError."""
    x, _ = _blobs(1.0, 3)
    with pytest.raises(ValueError, match="both classes"):
        compare_linear(x, np.zeros(len(x)), x, np.zeros(len(x)))
