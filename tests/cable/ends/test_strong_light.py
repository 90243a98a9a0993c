"""Hand-made cases for failures seen on simulated scenes under strong light: a plug
beyond the mask with a bright streak of the table's texture running on past it, and a
plug of the cable's width whose colour differs from the cable's by just under the step."""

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


def _look_beyond_streak_scene(with_plug: bool, seed: int):
    """The plug search beyond the tip of the streak scene's cable (mask ends at u = 99)."""
    image = _streak_scene(with_plug, np.random.default_rng(seed))
    mask = np.zeros(image.shape[:2], bool)
    mask[95:105, :100] = True
    return _plug_beyond(image, np.array([99.5, 99.5]), np.array([1.0, 0.0]), 9.0,
                        GraspOptions(), np.array([40.0, 200.0, 230.0]), mask)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_plug_beyond_the_mask_ends_at_its_face_not_where_a_streak_past_it_fades(seed):
    # under strong light the table's texture, a lighter streak along the axis past the
    # plug, stood out from the table's plane as much as the plug's run needs: the run went
    # on to where the streak fades, no far face was seen there, and the plug was lost
    plug = _look_beyond_streak_scene(True, seed)
    assert plug is not None
    assert abs(plug.end_uv[0] - 115.5) <= 1.5
    assert abs(plug.end_uv[1] - 100.0) <= 1.5


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_plug_beyond_a_bare_tip_where_only_a_streak_runs_on(seed):
    assert _look_beyond_streak_scene(False, seed) is None


def _washed_out_plug(plug_colour: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    # a cable 8 px wide along v = 99.5 from its tip at u = 40; its last 20 px a plug of
    # the cable's width whose colour differs from the cable's by 40 (under the 45 step)
    mask = np.zeros((200, 300), bool)
    mask[96:104, 40:281] = True
    image = np.full((200, 300, 3), 150, np.uint8)
    image[mask] = (250, 250, 200)
    image[96:104, 40:60] = plug_colour
    return mask, image


def test_a_plug_of_the_cables_width_whose_colour_lies_just_under_the_step():
    # under strong light a grey plug on a light cable differs from it by about 40 and
    # its ragged mask is no wider than the cable: neither cue held, the plug was lost
    from sensorimotor.cable import find_connector

    mask, image = _washed_out_plug((210, 210, 200))
    line = np.stack([np.linspace(40.0, 280.0, 25), np.full(25, 99.5)], axis=1)
    con = find_connector(mask, image, line, 8.0, np.array([250.0, 250.0, 200.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert con.found
    assert np.hypot(*(con.connector_uv - [49.5, 99.5])) < 1.5


def test_a_colour_change_under_half_the_step_is_still_no_plug():
    from sensorimotor.cable import find_connector

    mask, image = _washed_out_plug((230, 230, 200))  # 20 from the cable's colour
    line = np.stack([np.linspace(40.0, 280.0, 25), np.full(25, 99.5)], axis=1)
    con = find_connector(mask, image, line, 8.0, np.array([250.0, 250.0, 200.0]),
                         GraspOptions(), None, np.array([150.0, 150.0, 150.0]))
    assert not con.found
