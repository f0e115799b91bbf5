"""The share of picks that hold: each model's episode pick on a dataset's images, grasped at
its true depth in the image's own settled scene.

An image is rendered again from its seed (the same scene, state and pixels as its stored
PNG, checked), each model's probability map of it is thresholded and the episode's pixel rule
applied (:mod:`grasp_sim.episode.picking`), and the grasp from that pixel is made from the
settled state (:class:`grasp_sim.dataset.physical.GraspLab`), as for a physical label. The
``oracle`` and ``silhouette`` rules (the upper-rightmost pixel of the grasp region or of the
object, true depth, no snap) are grasped beside them. Stereo is left out of the grasp: this
measures the map, the robot validation the whole episode; a stereo-geometry model's map is
made, as in an episode, from the scene's stereo pair. Each map's ROC-AUC at the image's stored
candidates is reported beside (``map_auc``: for a filter-bank map the AUC of the stored
image's map, for a stereo-geometry one the AUC of what the robot sees).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from grasp_sim.dataset import Dataset
from grasp_sim.episode.settings import EpisodeSettings
from grasp_sim.exceptions import DatasetError

RULES = ("oracle", "silhouette")


@dataclass
class PickLabeller:
    """A ``render_sample`` labeller that grasps each model's pick (and the two rules').

    Attributes:
        models: Name -> model file.
        settings: The episode's pick settings (threshold, ROI, speckle size).
    """

    models: Mapping[str, str]
    settings: EpisodeSettings = field(default_factory=EpisodeSettings)
    candidates: np.ndarray | None = None
    seed: int = 0

    def __call__(self, lab, view, rgb: np.ndarray, whole: np.ndarray, rng) -> dict:
        from grasp_sim.dataset.physical import candidate_rng
        from grasp_sim.episode.picking import true_surface_point
        from grasp_sim.vision.geometry import GeometryClassifier, load_classifier

        depth, rig = view.depth_and_rig()
        grasp_mask, _ = view.masks()
        out: dict = {"rgb": rgb}
        for k, (name, path) in enumerate(self.models.items()):
            clf = load_classifier(path)
            if isinstance(clf, GeometryClassifier):
                lab.restore()  # the settled scene, not the one a model's grasp before left
                prob = self.stereo_map(clf, lab.scene, view.model)
            else:
                prob = clf.probability_map(rgb)
            pixel = self.pick(prob, rig, clf.pick_threshold)
            out[name] = self.outcome(lab, rig, depth, pixel, whole, candidate_rng(0, k), None)
            if self.candidates is not None:  # the map at the stored candidates, for its AUC
                out[name]["at_candidates"] = prob[self.candidates[:, 1], self.candidates[:, 0]]
        for k, (name, mask) in enumerate(zip(RULES, (grasp_mask, whole), strict=True)):
            from grasp_sim.episode.picking import choose_grasp_pixel

            pixel = choose_grasp_pixel(mask)
            point = None if pixel is None else true_surface_point(rig, depth, *pixel, 0)
            rng_k = candidate_rng(1, k)
            out[name] = self.outcome(lab, rig, depth, pixel, whole, rng_k, point)
        return out

    def stereo_map(self, clf, scene, camera) -> np.ndarray:
        """A stereo-geometry model's map as an episode makes it: the scene's pair through the
        image's camera model (noise and hand-eye error drawn from the image's seed), matched
        densely through the calibrated rig."""
        from grasp_sim.perception.camera_chain import observe

        seen = observe(scene, camera, self.seed)
        return clf.stereo_map(seen.left, seen.right, seen.pipeline)

    def pick(self, prob: np.ndarray, rig, threshold: float | None = None) -> tuple[int, int] | None:
        """The episode's pixel from a probability map (threshold, ROI, speckle, the rule);
        ``threshold`` is the map's own as in an episode (None: the settings')."""
        from grasp_sim.episode.picking import choose_grasp_pixel, good_in_workspace

        s = self.settings
        good = good_in_workspace(prob, s.map_threshold(threshold), rig, s)
        return choose_grasp_pixel(good, s.min_region_px)

    @staticmethod
    def outcome(lab, rig, depth, pixel, whole, rng, point) -> dict:
        """The grasp from a pixel (snapped true point unless ``point`` is given)."""
        if pixel is None:
            return {"pixel": None, "success": False, "failure": "no_grasp_point"}
        o = (
            lab.grasp_point(point, rng)
            if point is not None
            else lab.grasp_pixel(rig, depth, pixel, rng)
        )
        u, v = pixel
        return {
            "pixel": [int(u), int(v)],
            "on_object": bool(whole[v, u]),
            "success": o.success,
            "failure": o.failure,
        }


def dataset_spec(dataset: Dataset):
    """The :class:`~grasp_sim.dataset.DatasetSpec` a dataset folder was made with."""
    from grasp_sim.dataset import DatasetSpec, LabelSpec

    h = dataset.header
    labels = LabelSpec(**h["labels"])
    w, hgt = h["image_size"]
    return DatasetSpec(
        h["split"], int(h["seed"]), tuple(h["counts"].items()), w, hgt, dataset.perception, labels
    )


def _one(args: tuple) -> tuple[int, dict]:
    """Worker: one image's picks and outcomes."""
    from grasp_sim.dataset import render_sample

    models, spec, index, cls, seed, stored, candidates = args
    labeller = PickLabeller(models, candidates=candidates, seed=seed)
    sample = render_sample(cls, np.random.default_rng(seed), spec, labeller=labeller)
    result = dict(sample.labels)
    if not np.array_equal(result.pop("rgb"), stored):
        raise DatasetError(f"image {index} renders differently now: the world or renderer changed")
    return index, result


def pick_outcomes(
    models: Mapping[str, str], dataset: Dataset, indices: Sequence[int], workers: int = 1
) -> dict[str, dict]:
    """Each model's (and rule's) picks on the images, grasped; the share that held.

    Returns:
        Name -> ``{"picks", "held", "share", "no_pick", "on_object"}`` over the images.
    """
    if dataset.labels_spec.get("kind") not in ("physical", "both"):
        raise DatasetError(f"{dataset.root} has no physical labels: its scenes hold no arm")
    spec = dataset_spec(dataset)
    args = [
        (dict(models), spec, int(i), dataset.entries[i]["class"], int(dataset.entries[i]["seed"]),
         dataset.image(int(i)),
         np.array(dataset.physical_labels(int(i))["pixels"], int).reshape(-1, 2))
        for i in indices
    ]  # fmt: skip
    if workers > 1:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            results = dict(pool.imap_unordered(_one, args))
    else:
        results = dict(map(_one, args))
    out = {}
    for name in (*models, *RULES):
        rows = [results[i][name] for i in sorted(results)]
        picked = [r for r in rows if r["pixel"] is not None]
        held = sum(r["success"] for r in rows)
        out[name] = {
            "images": len(rows),
            "held": int(held),
            "share": held / len(rows) if rows else float("nan"),
            "no_pick": len(rows) - len(picked),
            "on_object": sum(r["on_object"] for r in picked),
        }
        if name in models:
            scores = [results[i][name]["at_candidates"] for i in sorted(results)]
            out[name]["map_auc"] = _map_auc(dataset, sorted(results), scores)
    return out


def _map_auc(dataset: Dataset, indices: Sequence[int], scores: Sequence[np.ndarray]) -> dict:
    """ROC-AUC of a map re-made on each image (for a stereo-geometry model, from the stereo
    pair: what the robot sees) at the stored candidates against their outcomes: all, near the
    object, on it (``training.outcome_aucs``)."""
    from grasp_sim.dataset.geometry import candidate_flags
    from grasp_sim.training import outcome_aucs

    flags = [candidate_flags(dataset, int(i))[1:] for i in indices]
    y, on, near = (np.concatenate(a) for a in zip(*flags, strict=True))
    return outcome_aucs(np.concatenate([np.asarray(s, float) for s in scores]), y, on, near)
