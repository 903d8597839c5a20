"""The replay keeps the robot in view, as a user sees it: replay.html of the kick scenario in headless Chromium,
screenshots after several virtual-time budgets (the animation plays on load), the robot's pixels near the centre.

Skips when no Chromium is installed (``apt-get install chromium``)."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from paloco_drake import simulate

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
WINDOW = (800, 600)
"""px; the screenshot's width and height."""
BUDGETS_MS = (1500, 3500, 7000)
"""ms of virtual time before each screenshot: walking, just after the 4 s kick, near the end."""
ROBOT_MIN_PIXELS = 1000
"""The robot covers about 2100 px of an 800 x 600 screenshot from the replay camera's distance."""
CENTRE_TOLERANCE = (0.1, 0.15)
"""Fractions of the width and height by which the robot's pixel centroid may miss the image centre."""


def browser() -> str | None:
    return next((path for path in map(shutil.which, BROWSERS) if path is not None), None)


def robot_pixels(image: np.ndarray) -> np.ndarray:
    """Mask of the robot in a screenshot (H, W, 3 in [0, 1]): its dark, grey geometry (go1.xml's rgba 0.15 and
    0.3), in blobs that do not touch the image's border (the dark horizon band and shaded ground do)."""
    from scipy import ndimage

    dark_grey = (image.max(axis=2) < 90 / 255) & (np.ptp(image, axis=2) < 10 / 255)
    labels, count = ndimage.label(dark_grey)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    inner = [label for label in range(1, count + 1) if label not in border]
    return np.isin(labels, inner)


@pytest.mark.slow
@pytest.mark.skipif(browser() is None, reason="no Chromium (apt-get install chromium)")
def test_the_kick_replay_keeps_the_robot_near_the_centre(tmp_path):
    import matplotlib.image

    assert simulate.main(["--scenario", "kick", "--html", "--out", str(tmp_path)]) == 0
    page = (tmp_path / "replay.html").resolve().as_uri()
    for budget in BUDGETS_MS:
        shot = tmp_path / f"replay_{budget}.png"
        command = [
            browser(),
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader",
            "--hide-scrollbars",
            f"--window-size={WINDOW[0]},{WINDOW[1]}",
            f"--virtual-time-budget={budget}",
            f"--screenshot={shot}",
            page,
        ]
        subprocess.run(command, check=True, capture_output=True, timeout=120)
        image = matplotlib.image.imread(shot)[..., :3]
        assert image.shape[:2] == (WINDOW[1], WINDOW[0])
        robot = robot_pixels(image)
        assert robot.sum() >= ROBOT_MIN_PIXELS, f"at {budget} ms the robot is out of view ({robot.sum()} px)"
        rows, columns = np.nonzero(robot)
        centre = (columns.mean() / WINDOW[0], rows.mean() / WINDOW[1])
        assert abs(centre[0] - 0.5) < CENTRE_TOLERANCE[0] and abs(centre[1] - 0.5) < CENTRE_TOLERANCE[1], (
            f"at {budget} ms the robot's centroid is at {centre[0]:.2f}, {centre[1]:.2f} of the image"
        )
