"""LDA against logistic regression on labelled features (the paper's section IV).

The paper fits Fisher's linear discriminant to 330,035 labelled features and reports
the confusion matrix [[178864, 26853], [10232, 114086]] (rows: true bad, good;
columns: predicted bad, good), concluding that a linear separation costs too much
accuracy (about 13% false positives). grasp_sim fits scikit-learn's
``LinearDiscriminantAnalysis`` on training features and scores held-out ones,
beside a maximum-likelihood logistic regression (scikit-learn, standardised
features, negligible regularisation) on the very same features, since logistic
regression is also a linear decision rule and is what the paper goes on to use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import confusion_matrix
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

# Near-unregularised logistic regression: maximum likelihood as in the paper's eq. (1),
# with just enough L2 to stay finite on separable data.
LOGISTIC_C = 1e4
LOGISTIC_MAX_ITER = 2000


@dataclass(frozen=True)
class Confusion:
    """A 2x2 confusion matrix, rows = true (bad, good), columns = predicted (bad, good).

    Attributes:
        matrix: Counts, shape (2, 2) int.
        method: Which classifier produced it.
    """

    matrix: np.ndarray
    method: str

    @property
    def total(self) -> int:
        """Number of scored features."""
        return int(self.matrix.sum())

    @property
    def accuracy(self) -> float:
        """Share of features classified correctly."""
        return float(np.trace(self.matrix) / self.matrix.sum())

    @property
    def false_positive_rate(self) -> float:
        """Bad points called good, over all bad points (the paper's "about 13%")."""
        tn, fp = self.matrix[0]
        return float(fp / max(tn + fp, 1))

    @property
    def false_negative_rate(self) -> float:
        """Good points called bad, over all good points."""
        fn, tp = self.matrix[1]
        return float(fn / max(fn + tp, 1))

    @property
    def precision(self) -> float:
        """Good points among those called good."""
        fp, tp = self.matrix[0, 1], self.matrix[1, 1]
        return float(tp / max(fp + tp, 1))


@dataclass(frozen=True)
class LinearComparison:
    """LDA and logistic regression scored on the same held-out features.

    Attributes:
        lda: LDA's confusion matrix.
        logistic: Logistic regression's confusion matrix.
        n_train: Number of training features.
        n_features: Feature dimension.
    """

    lda: Confusion
    logistic: Confusion
    n_train: int
    n_features: int


def compare_linear(
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_test: np.ndarray,
    y_test: np.ndarray,
    *,
    logistic_logit: np.ndarray | None = None,
) -> LinearComparison:
    """Fits LDA (and logistic regression) on one set and scores both on another.

    Args:
        x_train: Training features, shape (N, D).
        y_train: Training labels, shape (N,), 0 (bad) or 1 (good).
        x_test: Held-out features, shape (M, D).
        y_test: Held-out labels, shape (M,).
        logistic_logit: Logits of ``x_test`` from a logistic regression already fitted
            on the same training features (e.g. the trained ``full`` classifier), shape
            (M,); without it one is fitted here (scikit-learn).

    Returns:
        Both confusion matrices on the held-out features.
    """
    x_train = np.asarray(x_train, dtype=np.float64)
    x_test = np.asarray(x_test, dtype=np.float64)
    y_train = np.asarray(y_train).astype(np.int64)
    y_test = np.asarray(y_test).astype(np.int64)
    if set(np.unique(y_train)) != {0, 1}:
        raise ValueError("training labels must contain both classes 0 and 1")
    lda = LinearDiscriminantAnalysis(solver="svd").fit(x_train, y_train)
    if logistic_logit is None:
        logistic = make_pipeline(
            StandardScaler(), LogisticRegression(C=LOGISTIC_C, max_iter=LOGISTIC_MAX_ITER)
        ).fit(x_train, y_train)
        predicted = logistic.predict(x_test)
    else:
        predicted = (np.asarray(logistic_logit).reshape(-1) >= 0).astype(np.int64)
    return LinearComparison(
        lda=Confusion(confusion_matrix(y_test, lda.predict(x_test), labels=[0, 1]), "LDA"),
        logistic=Confusion(
            confusion_matrix(y_test, predicted, labels=[0, 1]), "logistic regression"
        ),
        n_train=int(x_train.shape[0]),
        n_features=int(x_train.shape[1]),
    )
