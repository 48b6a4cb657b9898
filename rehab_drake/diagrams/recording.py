"""Meshcat recordings saved as standalone HTML files (Drake's own ``Meshcat``)."""

from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform  # noqa: F401  (re-exported for camera poses)


def MakeMeshcat() -> Meshcat:
    """A Meshcat server for recording headless (no browser needed)."""
    return Meshcat()


def SetCamera(meshcat: Meshcat, p_WCamera, p_WTarget) -> None:
    """Points the default camera from ``p_WCamera`` at ``p_WTarget`` (world frame, m)."""
    meshcat.SetCameraPose(np.asarray(p_WCamera, float), np.asarray(p_WTarget, float))


def SaveRecording(meshcat: Meshcat, path) -> Path:
    """Publishes the recording of ``meshcat`` and writes it as one standalone HTML file.

    The file embeds all scripts and the animation, so it opens offline in a browser.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meshcat.PublishRecording()
    path.write_text(meshcat.StaticHtml(), encoding="utf-8")
    return path
