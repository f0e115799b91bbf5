"""Pictures and videos of what grasp_sim saw (pure arrays in, files out).

Kept apart from the vision core and the world: both hand plain arrays here. PNGs, like
every file that must appear whole or not at all, are written through
:func:`write_atomic`: a temporary ``<name>.<pid>.tmp`` beside the file, then a rename.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from grasp_sim.exceptions import OutputDirError

TMP_SUFFIX = ".tmp"  # what a file being written is called until its rename


def overlay_map(
    image: np.ndarray,
    prob: np.ndarray | None = None,
    good: np.ndarray | None = None,
    pixel: tuple[int, int] | None = None,
    *,
    alpha: float = 0.55,
) -> np.ndarray:
    """The image with a probability heat map, good points in black and the pick marked.

    Like the paper's Figure 3: black pixels are the good grasping points, the cross is the
    chosen (upper-rightmost) point.

    Args:
        image: RGB uint8 (H, W, 3).
        prob: Probability map (H, W) in [0, 1], drawn with the ``jet`` colour map.
        good: Bool (H, W) good points, drawn black.
        pixel: (u, v) of the chosen point, drawn as a white-and-red cross.
        alpha: Opacity of the heat map.

    Returns:
        RGB uint8 (H, W, 3).
    """
    import cv2
    import matplotlib

    out = image.astype(np.float32)
    if prob is not None:
        heat = matplotlib.colormaps["jet"](np.clip(prob, 0.0, 1.0))[..., :3] * 255.0
        out = (1.0 - alpha) * out + alpha * heat
    out = out.clip(0, 255).astype(np.uint8)
    if good is not None:
        out[np.asarray(good, bool)] = 0
    if pixel is not None:
        u, v = int(pixel[0]), int(pixel[1])
        cv2.drawMarker(out, (u, v), (255, 255, 255), cv2.MARKER_CROSS, 25, 5)
        cv2.drawMarker(out, (u, v), (255, 0, 0), cv2.MARKER_CROSS, 25, 2)
    return out


def write_atomic(path: Path, data: bytes) -> None:
    """Writes ``data`` to ``path`` through ``<path>.<pid>.tmp`` and a rename.

    The process id keeps two processes writing the same file (workers filling one cache)
    off each other's temporary; the last rename wins, whole.
    """
    tmp = path.with_name(f"{path.name}.{os.getpid()}{TMP_SUFFIX}")
    with open(tmp, "wb") as fh:
        fh.write(data)
    os.replace(tmp, path)


def encode_png(image: np.ndarray) -> bytes:
    """An image as PNG bytes.

    Args:
        image: RGB uint8 (H, W, 3), grey uint8 (H, W), or a bool mask (H, W), encoded
            as 0/255.

    Raises:
        OutputDirError: The image cannot be encoded.
    """
    import cv2

    image = np.ascontiguousarray(image)
    if image.dtype == bool:
        image = image.astype(np.uint8) * 255
    elif image.ndim == 3:
        image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
    try:
        ok, buf = cv2.imencode(".png", image)
    except cv2.error as exc:
        shape = image.shape
        raise OutputDirError(f"cannot encode an image of shape {shape} as PNG ({exc})") from None
    if not ok:
        raise OutputDirError(f"cannot encode an image of shape {image.shape} as PNG")
    return buf.tobytes()


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Writes an image as PNG (:func:`encode_png`), atomically (:func:`write_atomic`),
    creating its folder.

    Returns:
        ``path``.

    Raises:
        OutputDirError: The image cannot be encoded or the file cannot be written.
    """
    path = Path(path)
    ensure_parent(path)
    data = encode_png(image)
    try:
        write_atomic(path, data)
    except OSError as exc:
        raise OutputDirError(f"cannot write {path} ({exc})") from None
    return path


def write_video(path: str | Path, frames: Sequence[np.ndarray], fps: float = 25.0) -> Path:
    """Writes RGB frames as an mp4 (OpenCV, mp4v) or, for a ``.gif`` path, a GIF (Pillow)."""
    path = Path(path)
    ensure_parent(path)
    if not frames:
        raise ValueError("no frames to write")
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        try:
            images[0].save(
                path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0
            )
        except OSError as e:  # a full disk or a folder gone since the check: one line
            raise OutputDirError(f"cannot write video {path}: {e.strerror or e}") from None
        return path
    import cv2

    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    if not writer.isOpened():
        raise OutputDirError(f"cannot write video {path}")
    try:
        for f in frames:
            writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    finally:
        writer.release()
    return path


def ensure_parent(path: Path) -> None:
    """Creates the folder of ``path``; OutputDirError (one line) if it cannot."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputDirError(f"cannot create folder {path.parent}: {exc.strerror}") from None
