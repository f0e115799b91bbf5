"""Headless rendering of a compiled scene: RGB, depth and segmentation from named cameras.

One ``mujoco.Renderer`` per scene, reused for every image and mode (creating a GL
context costs far more than a frame). Shadows and reflections are off by default: a
shadow-casting light costs about 80 ms a 640x480 frame on the CPU renderer vs about
10 ms without (facts.md).
"""

from __future__ import annotations

import mujoco
import numpy as np

import grasp_sim  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

BACKGROUND_ID = -1  # segmentation id of pixels that show no geom
_GEOM = int(mujoco.mjtObj.mjOBJ_GEOM)  # a plain int: comparing arrays with the enum is slow


class SceneRenderer:
    """RGB / depth / geom-id images of one model from its named cameras.

    Args:
        model: The compiled model.
        width, height: Image size [px]; the model's offscreen buffer must be at least this.
        shadows: Render shadows (slow on CPU renderers).
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, *, shadows: bool = False):
        self.model = model
        self.width, self.height = int(width), int(height)
        self._renderer = mujoco.Renderer(model, height=self.height, width=self.width)
        self._shadows = shadows
        self._option = mujoco.MjvOption()

    def close(self) -> None:
        """Frees the GL context (also done when the object is collected)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _update(self, data: mujoco.MjData, camera: str) -> None:
        self._renderer.update_scene(data, camera=camera, scene_option=self._option)
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self._shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False

    def rgb(self, data: mujoco.MjData, camera: str) -> np.ndarray:
        """RGB image (H, W, 3) uint8 from the named camera."""
        self._update(data, camera)
        return self._renderer.render().copy()

    def depth(self, data: mujoco.MjData, camera: str) -> np.ndarray:
        """Depth (H, W) float32 [m] along the camera's optical axis (not along the ray)."""
        self._renderer.enable_depth_rendering()
        try:
            self._update(data, camera)
            return self._renderer.render().astype(np.float32)
        finally:
            self._renderer.disable_depth_rendering()

    def geom_ids(self, data: mujoco.MjData, camera: str) -> np.ndarray:
        """Geom id (H, W) int32 of the visible geom at each pixel; BACKGROUND_ID elsewhere."""
        self._renderer.enable_segmentation_rendering()
        try:
            self._update(data, camera)
            seg = self._renderer.render()
        finally:
            self._renderer.disable_segmentation_rendering()
        ids = seg[..., 0].astype(np.int32)
        ids[seg[..., 1] != _GEOM] = BACKGROUND_ID
        return ids

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: the GL library may already be gone
            pass
