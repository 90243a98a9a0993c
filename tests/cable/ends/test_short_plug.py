"""A plug shorter than the cable is wide (14 px long on a cable whose mask is 13 px wide)
is a connector where its samples are both wider than the cable and of another colour:
3/4 of a width will do there (one width else). Where it was refused, the bare end's tip
was put at the plug's inner face, the plug read as a strand the end butts against."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import CableOptions, estimate_grasps
from sensorimotor.cable.grasp import find_connector
from sensorimotor.cable.segment import segment_cable


def _bar_with_plug(plug_len: int, plug_colour: tuple[int, int, int]) -> np.ndarray:
    """A red bar 13 px wide from u = 200 to the right border, a plug 27 px wide and
    ``plug_len`` long before it (its face at u = 200 - plug_len), on a grey table."""
    image = np.full((240, 400, 3), 150, np.uint8)
    image[114:127, 200:] = (40, 40, 230)
    image[107:134, 200 - plug_len:200] = plug_colour
    return image


@pytest.mark.parametrize("plug_len", [11])
def test_a_short_plug_of_another_colour_is_found(plug_len):
    image = _bar_with_plug(plug_len, (200, 60, 20))
    seg = segment_cable(image)
    line = np.stack([np.arange(200.0 - plug_len, 400.0), np.full(400 - 200 + plug_len, 120.0)],
                    axis=1)
    con = find_connector(seg.mask, image, line, 13.0, np.array([40.0, 40.0, 230.0]))
    assert con.found
    assert abs(con.connector_uv[0] - (200.0 - 0.5 * plug_len)) < 2.0
    assert abs(con.end_uv[0] - (200.0 - plug_len)) < 2.0


def test_a_short_wide_run_of_the_cables_colour_is_no_plug():
    """Only wider, not of another colour (a crossing's stub): still a width at least."""
    image = _bar_with_plug(11, (40, 40, 230))
    seg = segment_cable(image)
    line = np.stack([np.arange(189.0, 400.0), np.full(211, 120.0)], axis=1)
    con = find_connector(seg.mask, image, line, 13.0, np.array([40.0, 40.0, 230.0]))
    assert not con.found


@pytest.mark.parametrize(("seed", "condition", "index", "lighting", "distractors", "tip"), [
    # bench draws: a blue plug 14.6 px long on a red cable 13 px wide (clutter, seed 2,
    # image 24), and a plug in high light (seed 4, image 50)
    (2, 5, 24, "normal", (3, 8), (225.2, 262.0)),
    (4, 2, 50, "high", None, (474.5, 67.9)),
])
def test_the_bench_short_plugs(bench_cable_scene, end_near, seed, condition, index, lighting,
                               distractors, tip):
    scene = bench_cable_scene(seed, condition, index, lighting, distractors)
    k = int(np.argmin(np.hypot(*(scene.ends_uv - tip).T)))
    end = end_near(estimate_grasps(scene.image, CableOptions()), scene.ends_uv[k])
    assert end.has_connector
    assert np.hypot(*(end.connector_uv - scene.connector_uv[k])) < 5.0
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
