"""Hand-made cases for failures seen on simulated scenes under strong light: a plug
beyond the mask with a bright streak of the table's texture running on past it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sensorimotor.cable.grasp import GraspOptions, _plug_beyond


def _streak_scene(plug: bool, rng: np.random.Generator) -> np.ndarray:
    # a table (150, 170, 190); a cable 9 px wide along v = 100 up to its tip at u = 100;
    # a streak of the table 25 lighter and 15 px wide along the axis from u = 116 to 140,
    # fading out over 20 px; with ``plug``, a dark red plug 18 px wide from u = 100 to 116
    image = np.empty((200, 300, 3), np.float64)
    image[:] = (150.0, 170.0, 190.0)
    image[95:105, :100] = (40.0, 200.0, 230.0)
    fade = np.clip((160.0 - np.arange(300)) / 20.0, 0.0, 1.0) * (np.arange(300) >= 116)
    image[93:108] += 25.0 * fade[None, :, None]
    if plug:
        image[91:110, 100:116] = (30.0, 30.0, 200.0)
    image = cv2.GaussianBlur(image, (0, 0), 1.0) + rng.normal(0.0, 1.5, image.shape)
    return np.clip(image + 0.5, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_plug_beyond_the_mask_ends_at_its_face_not_where_a_streak_past_it_fades(seed):
    # under strong light the table's texture, a lighter streak along the axis past the
    # plug, stood out from the table's plane as much as the plug's run needs: the run went
    # on to where the streak fades, no far face was seen there, and the plug was lost
    rng = np.random.default_rng(seed)
    image = _streak_scene(True, rng)
    mask = np.zeros(image.shape[:2], bool)
    mask[95:105, :100] = True
    plug = _plug_beyond(image, np.array([99.5, 99.5]), np.array([1.0, 0.0]), 9.0,
                        GraspOptions(), np.array([40.0, 200.0, 230.0]), mask)
    assert plug is not None
    assert abs(plug.end_uv[0] - 115.5) <= 1.5
    assert abs(plug.end_uv[1] - 100.0) <= 1.5


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_plug_beyond_a_bare_tip_where_only_a_streak_runs_on(seed):
    rng = np.random.default_rng(seed)
    image = _streak_scene(False, rng)
    mask = np.zeros(image.shape[:2], bool)
    mask[95:105, :100] = True
    plug = _plug_beyond(image, np.array([99.5, 99.5]), np.array([1.0, 0.0]), 9.0,
                        GraspOptions(), np.array([40.0, 200.0, 230.0]), mask)
    assert plug is None
