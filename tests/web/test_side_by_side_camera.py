"""The side-by-side view's camera clear of the control panel (`app.web.side_by_side`)."""

from __future__ import annotations

import numpy as np
import pytest

from app.core.task import CameraPreset
from app.web.side_by_side import FRAMED_HEIGHT_PX, PANEL_PX, open_view_camera


@pytest.mark.parametrize("fov", [np.radians(75.0), np.radians(50.0)])
def test_what_the_camera_centred_stands_mid_way_across_the_open_part(fov: float) -> None:
    camera = CameraPreset((1.0, -3.0, 1.5), (1.0, 0.0, 1.0))
    moved = open_view_camera(camera, fov)
    position, look_at = np.asarray(moved.position), np.asarray(moved.look_at)
    shift = look_at - np.asarray(camera.look_at)
    # A sideways move of the camera and its look-at together: same view direction.
    assert np.allclose(position - np.asarray(camera.position), shift)
    assert shift[2] == pytest.approx(0.0) and shift[0] > 0  # to the view's right (+x here)
    # The old centre, seen from the moved camera, stands PANEL_PX / 2 left of the view's
    # centre in a FRAMED_HEIGHT_PX-high view: mid-way across the part the panel leaves.
    forward = (look_at - position) / np.linalg.norm(look_at - position)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    seen = np.asarray(camera.look_at) - position
    px_per_m = FRAMED_HEIGHT_PX / 2 / (seen @ forward * np.tan(fov / 2))
    assert seen @ right * px_per_m == pytest.approx(-PANEL_PX / 2)
