"""Where grasp_sim finds its shipped files (assets and trained models)."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
# The repository root holds assets/, models/ and experiments/ beside the package
# (an editable install, the layout the README uses).
REPO_ROOT = PACKAGE_DIR.parent
ASSETS_DIR = Path(os.environ.get("GRASP_SIM_ASSETS", REPO_ROOT / "assets"))
MODELS_DIR = Path(os.environ.get("GRASP_SIM_MODELS", REPO_ROOT / "models"))
EXPERIMENTS_DIR = REPO_ROOT / "experiments"
