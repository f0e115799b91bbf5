"""Grasp-point sources: what proposes where to grasp, given what the episode rendered.

A source implements :class:`GraspSource`: it looks at an :class:`Observation` and returns a
:class:`Pick`, either a probability map (the episode then chooses the pixel: threshold,
workspace ROI, speckle removal, the upper-rightmost rule) or a pixel of its own choosing.
The pick also says how its 3-D point is found: by stereo, or as the true surface point.

Kinds shipped here:
    :class:`ClassifierSource`: a feature set's trained classifier (``models/``).
    :class:`GeometrySource`: the stereo-geometry classifier (where a pixel's 3-D point lies
        on the object), from a model file.
    :class:`OracleSource`: the upper-rightmost pixel of the ground-truth grasp region, at its
        true depth (the ceiling of the manipulation part).
    :class:`RandomSource`: a random pixel on the object, triangulated like a classifier's
        pick (the floor).
    :class:`SilhouetteSource`: the upper-rightmost pixel of the whole object, at its true
        depth: the oracle's geometry without its knowledge of the grasp region (a control:
        when it grasps as well as the oracle, a run cannot see grasp-point quality).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from grasp_sim.episode.picking import choose_grasp_pixel
from grasp_sim.exceptions import UnknownNameError
from grasp_sim.vision import FEATURE_SETS, GraspClassifier, load_model
from grasp_sim.vision.geometry import GeometryClassifier
from grasp_sim.world.cameras import StereoRig


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Observation:
    """What the episode rendered before the grasp, as a source sees it.

    A vision source looks at the images and the rig only; the ground-truth fields are there
    for the baselines that are allowed to see the truth.

    Attributes:
        left: Left RGB image (H, W, 3), uint8.
        right: Right RGB image (H, W, 3), uint8.
        rig: The stereo head (intrinsics, baseline, poses).
        rng: The episode's pick stream; draw from it, never from global state.
        depth: Ground truth: left depth (H, W) along the optical axis [m].
        grasp_mask: Ground truth: bool (H, W), the object's grasp region in the left image.
        object_mask: Ground truth: bool (H, W), the object in the left image.
        pipeline_rig: The calibrated rig the episode's stereo triangulates with (its
            estimate of the head, not the truth); None: ``rig``.
    """

    left: np.ndarray
    right: np.ndarray
    rig: StereoRig
    rng: np.random.Generator
    depth: np.ndarray
    grasp_mask: np.ndarray
    object_mask: np.ndarray
    pipeline_rig: object = None


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Pick:
    """A source's proposal for one observation.

    Attributes:
        prob: Probability map (H, W) in [0, 1] of good grasp points: the episode chooses the
            pixel from it. None when the source chose ``pixel`` itself.
        pixel: (u, v) [px] the source chose itself (ignored when ``prob`` is given); None
            with ``prob`` None means it saw nothing to grasp.
        region: Bool (H, W) map that ``pixel`` was chosen from, for pictures, or None.
        true_depth: The 3-D point is the true surface point at the pixel (rendered depth)
            instead of the stereo's triangulation.
        snap: The pick may sit just off a silhouette: stereo (and the true point) take the
            nearest surface within :attr:`EpisodeSettings.snap_px` of the pixel.
        threshold: The map's own good-point threshold (a model file's operating point,
            :attr:`GraspClassifier.pick_threshold`); None takes
            :attr:`EpisodeSettings.threshold`.
    """

    prob: np.ndarray | None = None
    pixel: tuple[int, int] | None = None
    region: np.ndarray | None = None
    true_depth: bool = False
    snap: bool = False
    threshold: float | None = None


@runtime_checkable
class GraspSource(Protocol):
    """Anything that proposes a grasp point from an observation.

    Attributes:
        name: Recorded as the episode record's ``features``.
    """

    name: str

    def propose(self, observation: Observation) -> Pick:
        """The proposal for one observation."""
        ...


@dataclass(frozen=True)
class ClassifierSource:
    """A trained grasp-point classifier: its probability map of the left image.

    Attributes:
        name: The source's name (the feature set for a shipped model).
        classifier: The classifier.
    """

    name: str
    classifier: GraspClassifier

    @classmethod
    def shipped(cls, features: str, perception: str | None = None) -> ClassifierSource:
        """The shipped model of a feature set for a camera preset (loaded once per process).

        Raises:
            ModelFileError: The model file is missing, corrupt or of another feature set.
        """
        return cls(features, _shipped_classifier(features, perception))

    def propose(self, observation: Observation) -> Pick:
        """The classifier's map and its own threshold, if it has one; the pick snaps (its
        good points straddle silhouettes)."""
        prob = self.classifier.probability_map(observation.left)
        return Pick(prob=prob, snap=True, threshold=self.classifier.pick_threshold)


@dataclass(frozen=True)
class GeometrySource:
    """The stereo-geometry classifier (:mod:`grasp_sim.vision.geometry`): the pair matched
    densely, each pixel's 3-D point placed on the object, its map of P(the grasp holds).

    Attributes:
        name: The source's name.
        classifier: The fitted model.
    """

    name: str
    classifier: GeometryClassifier

    def propose(self, observation: Observation) -> Pick:
        """The map from the pair through the episode's calibrated rig; the pick snaps."""
        rig = observation.pipeline_rig or observation.rig
        prob = self.classifier.stereo_map(observation.left, observation.right, rig)
        return Pick(prob=prob, snap=True, threshold=self.classifier.pick_threshold)


@dataclass(frozen=True)
class TrueMaskSource:
    """The upper-rightmost pixel of a rendered ground-truth mask, at its true depth.

    Attributes:
        name: The source's name.
        mask: The :class:`Observation` field it picks on (``grasp_mask``, ``object_mask``).
    """

    name: str
    mask: str

    def propose(self, observation: Observation) -> Pick:
        """The pixel rule on the mask; the 3-D point from the rendered depth."""
        mask = getattr(observation, self.mask)
        return Pick(pixel=choose_grasp_pixel(mask), region=mask, true_depth=True)


@dataclass(frozen=True)
class OracleSource(TrueMaskSource):
    """The upper-rightmost pixel of the true grasp region, at its true depth."""

    name: str = "oracle"
    mask: str = "grasp_mask"


@dataclass(frozen=True)
class SilhouetteSource(TrueMaskSource):
    """The oracle's rule and true depth on the whole object mask: geometry without grasp
    knowledge."""

    name: str = "silhouette"
    mask: str = "object_mask"


@dataclass(frozen=True)
class RandomSource:
    """A uniformly random pixel of the object, triangulated by stereo."""

    name: str = "random"

    def propose(self, observation: Observation) -> Pick:
        """One draw from the observation's rng (none when no object pixel is seen)."""
        mask = observation.object_mask
        v, u = np.nonzero(mask)
        pixel = None
        if v.size:
            i = int(observation.rng.integers(v.size))
            pixel = (int(u[i]), int(v[i]))
        return Pick(pixel=pixel, region=mask)


BASELINE_SOURCES = {
    "oracle": OracleSource,
    "random": RandomSource,
    "silhouette": SilhouetteSource,
}
BASELINES = tuple(BASELINE_SOURCES)  # ("oracle", "random", "silhouette")


def check_source(features: str) -> str:
    """Validates a grasp-point source name (a feature set or a baseline).

    Returns:
        The name.

    Raises:
        UnknownNameError: Neither (the message lists the known names).
    """
    if features not in FEATURE_SETS and features not in BASELINES:
        raise UnknownNameError("feature set", features, [*FEATURE_SETS, *BASELINES])
    return features


def make_source(name: str, perception: str | None = None) -> GraspSource:
    """The grasp-point source of a name: a feature set's shipped classifier or a baseline.

    ``perception`` (the episode's camera preset) picks the model trained on that preset's
    images where ``models/`` has one (:func:`grasp_sim.vision.model_path`).

    Raises:
        UnknownNameError: An unknown name (the message lists the known names).
        ModelFileError: A feature set whose shipped model is missing or corrupt.
    """
    check_source(name)
    if name in BASELINE_SOURCES:
        return BASELINE_SOURCES[name]()
    return ClassifierSource.shipped(name, perception)


@functools.cache
def _shipped_classifier(features: str, perception: str | None = None) -> GraspClassifier:
    """The shipped classifier of a feature set for a camera preset, loaded once per process."""
    return load_model(features, expect=features, perception=perception)
