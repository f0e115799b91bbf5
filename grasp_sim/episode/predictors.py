"""A user's predictor as a grasp-point source: ``module:callable`` or ``file.py:callable``.

The callable is one of:
    a :class:`~grasp_sim.episode.sources.GraspSource` (an object with ``propose``), or a
        class of one, made with no arguments: it gets the whole :class:`Observation`;
    a plain function ``f(left, right, rig)`` of the two RGB images (H, W, 3) uint8 and the
        :class:`~grasp_sim.world.cameras.StereoRig`: it sees what a robot sees, no truth.

Either returns a :class:`Pick`, a probability map (H, W) in [0, 1] (the episode then chooses
the pixel as for a classifier), a pixel ``(u, v)`` [px], or None (nothing to grasp). A map or
pixel may snap to the nearest surface like a classifier's pick. Anything else raises
:class:`~grasp_sim.exceptions.PredictorError`; in an experiment that is the trial's error.

:func:`probe` calls a predictor once on a grey image before any trial, so that one that raises
or returns the wrong shape is reported at once.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import inspect
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from grasp_sim.episode.sources import GraspSource, Observation, Pick
from grasp_sim.exceptions import PredictorError
from grasp_sim.world.cameras import make_rig

PROBE_GREY = 128  # the probe image's value in every channel
PROBE_DEPTH_M = 1.0


def is_predictor_spec(name: str) -> bool:
    """Whether a name reads as ``module:callable`` (or ``file.py:callable``)."""
    module, sep, attr = name.rpartition(":")
    return bool(sep and module and attr.isidentifier())


@dataclass(frozen=True)
class LoadedPredictor:
    """An imported predictor.

    Attributes:
        spec: ``module:callable`` as given.
        target: The GraspSource or plain function.
        module_file: The file of its module, or None (a built-in or namespace module).
    """

    spec: str
    target: Any
    module_file: str | None

    @property
    def is_source(self) -> bool:
        """Whether the target is a GraspSource (else a plain function)."""
        return callable(getattr(self.target, "propose", None))


@functools.cache
def load_predictor(spec: str) -> LoadedPredictor:
    """Imports ``module:callable`` (or ``path/file.py:callable``), once per process.

    Raises:
        PredictorError: The module cannot be imported (or raises while imported), lacks
            the name, or the name is neither a GraspSource nor callable.
    """
    module_name, _, attr = spec.rpartition(":")
    try:
        module = _import(module_name)
    except Exception as exc:  # noqa: BLE001 - whatever user code raises is a user mistake
        raise PredictorError(f"predictor {spec!r} cannot be imported: {_describe(exc)}") from None
    if not hasattr(module, attr):
        raise PredictorError(f"predictor {spec!r}: module {module_name!r} has no {attr!r}")
    target = getattr(module, attr)
    if inspect.isclass(target):
        try:
            target = target()
        except Exception as exc:  # noqa: BLE001
            raise PredictorError(f"predictor {spec!r} cannot be made: {_describe(exc)}") from None
    if not callable(getattr(target, "propose", None)) and not callable(target):
        raise PredictorError(f"predictor {spec!r} is neither a GraspSource nor callable")
    module_file = getattr(module, "__file__", None)
    return LoadedPredictor(spec, target, None if module_file is None else str(module_file))


def _import(module_name: str) -> Any:
    """A module by dotted name, or a ``.py`` file by path (under a name of its own)."""
    if not module_name.endswith(".py"):
        return importlib.import_module(module_name)
    path = Path(module_name).expanduser().resolve()
    if not path.is_file():
        raise FileNotFoundError(f"no file {path}")
    name = "grasp_sim_predictor_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses and pickling look their module up here
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


@dataclass(frozen=True)
class PredictorSource:
    """A loaded predictor as a :class:`GraspSource` that checks what it returns.

    Attributes:
        name: The arm name (the spec), recorded as ``features``.
        predictor: The imported predictor.
    """

    name: str
    predictor: LoadedPredictor

    def propose(self, observation: Observation) -> Pick:
        """The predictor's answer as a Pick.

        Raises:
            PredictorError: It returned something other than a Pick, map, pixel or None.
        """
        target = self.predictor.target
        if self.predictor.is_source:
            result = target.propose(observation)
        else:
            result = target(observation.left, observation.right, observation.rig)
        return as_pick(result, observation.left.shape[:2], self.name)


def as_pick(result: Any, shape: tuple[int, int], name: str) -> Pick:
    """A predictor's return value as a Pick (see the module docstring).

    Args:
        result: What the predictor returned.
        shape: (H, W) of the left image [px].
        name: The predictor, for the message.

    Raises:
        PredictorError: Not a Pick, a map of ``shape`` in [0, 1], a pixel in the image or None;
            a Pick whose ``threshold`` is not a number in (0, 1).
    """
    if isinstance(result, Pick):
        t = result.threshold
        if t is not None and not (
            isinstance(t, (int, float, np.floating)) and not isinstance(t, bool) and 0.0 < t < 1.0
        ):
            raise PredictorError(
                f"predictor {name!r} returned a Pick whose threshold is {t!r}: a number in (0, 1)"
                " or None"
            )
        return result
    if result is None:
        return Pick()
    try:
        arr = np.asarray(result, dtype=float)
    except (TypeError, ValueError):
        raise PredictorError(f"predictor {name!r} returned a {type(result).__name__}") from None
    h, w = shape
    if arr.shape == (h, w):
        if not (np.all(np.isfinite(arr)) and arr.min() >= 0.0 and arr.max() <= 1.0):
            raise PredictorError(f"predictor {name!r} returned a map with values outside [0, 1]")
        return Pick(prob=arr, snap=True)
    if arr.shape == (2,) and np.all(arr == np.round(arr)):
        u, v = int(arr[0]), int(arr[1])
        if not (0 <= u < w and 0 <= v < h):
            raise PredictorError(f"predictor {name!r} returned pixel {(u, v)} outside {w}x{h}")
        return Pick(pixel=(u, v), snap=True)
    raise PredictorError(
        f"predictor {name!r} returned shape {arr.shape}: expected a map ({h}, {w})"
        " or a pixel (u, v)"
    )


def probe_observation(width: int, height: int) -> Observation:
    """A grey stereo pair of the given size [px] with the layout's rig and empty truth."""
    image = np.full((height, width, 3), PROBE_GREY, np.uint8)
    empty = np.zeros((height, width), bool)
    return Observation(
        left=image,
        right=image.copy(),
        rig=make_rig(width, height),
        rng=np.random.default_rng(0),
        depth=np.full((height, width), PROBE_DEPTH_M),
        grasp_mask=empty,
        object_mask=empty.copy(),
    )


def probe(source: GraspSource, width: int, height: int) -> Pick:
    """Calls a source once on :func:`probe_observation`.

    Raises:
        PredictorError: It raised, or returned something that is not a pick of that image.
    """
    try:
        return source.propose(probe_observation(width, height))
    except PredictorError:
        raise
    except Exception as exc:  # noqa: BLE001 - user code
        raise PredictorError(
            f"predictor {source.name!r} failed on a probe image: {_describe(exc)}"
        ) from None


def _describe(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[-1] if lines else ''}".rstrip(": ")
