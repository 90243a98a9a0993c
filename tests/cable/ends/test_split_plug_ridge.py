"""A plug whose lighter ridge matches the table splits in the mask along its length
into two strips (a fork); the trace follows one of them, and the plug's centre and tip
came out on that strip, half a plug width to the side. Its chords are read once more
across the mask closed over the slit."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import _closed_sections
from sensorimotor.cable.trace import cross_sections


def _fork(slit: int, gap_to_strand: int | None = None) -> np.ndarray:
    mask = np.zeros((60, 80), bool)
    mask[20:28, :] = True  # the cable's strip (and the plug's first one), 8 px
    mask[28 + slit:36 + slit, 30:60] = True  # the plug's second strip
    if gap_to_strand is not None:  # another strand beyond the plug, parallel to it
        top = 36 + slit + gap_to_strand
        mask[top:top + 8, :] = True
    return mask


def test_closed_sections_read_the_whole_plug_across_a_slit():
    mask = _fork(slit=2)
    points = np.array([[40.0, 23.5], [45.0, 23.5], [50.0, 23.5]])
    along = np.array([[1.0, 0.0]] * 3)
    off, width = cross_sections(mask, points, along, 30)
    np.testing.assert_array_equal(width, 8.0)  # one strip
    off_c, width_c = _closed_sections(mask, points, along, 30, 8.0)
    np.testing.assert_array_equal(width_c, 18.0)  # both strips and the slit
    # the normal of +u is +v: the plug's middle (row 28.5 + 0.5 = 29) lies 5 px below
    # the points' row 23.5, on the pixel grid's half-pixel run centre
    np.testing.assert_allclose(off_c, off + 5.0)


def test_a_strand_beyond_the_closing_is_not_joined():
    mask = _fork(slit=2, gap_to_strand=7)
    points = np.array([[40.0, 23.5], [45.0, 23.5]])
    along = np.array([[1.0, 0.0]] * 2)
    _, width_c = _closed_sections(mask, points, along, 40, 8.0)
    np.testing.assert_array_equal(width_c, 18.0)  # the 7 px gap stays open (side 5)


@pytest.mark.parametrize(("seed", "index", "end"), [(12, 22, 1), (10, 19, 1), (12, 90, 1)])
def test_a_forked_plug_is_centred(bench_cable_scene, seed, index, end, end_near):
    # bench normal-light scenes (condition 0) whose plug the mask splits along its ridge;
    # the tip and the plug's centre were 5-7 px to the side
    scene = bench_cable_scene(seed, 0, index, "normal")
    result = estimate_grasps(scene.image)
    assert result
    got = end_near(result, scene.ends_uv[end])
    assert np.hypot(*(got.end_uv - scene.ends_uv[end])) < 3.0
    assert np.hypot(*(got.connector_uv - scene.connector_uv[end])) < 3.0


def test_a_strand_beside_a_thin_plug_mask_is_not_taken_for_its_second_strip(
        bench_cable_scene, end_near):
    # normal light, seed 3, image 87: the red plug's mask is a thin line along its axis
    # and a loop of the white cable passes within a few pixels of it; closed, the chords
    # spanned line and strand, and the plug's centre moved off it and was lost; the far
    # strip is not of the plug's colour, so the chords are kept as the mask gives them
    scene = bench_cable_scene(3, 0, 87, "normal")
    result = estimate_grasps(scene.image)
    true_end = np.array([436.0, 258.0])
    k = int(np.argmin(np.hypot(*(scene.ends_uv - true_end).T)))
    got = end_near(result, scene.ends_uv[k])
    assert np.hypot(*(got.end_uv - scene.ends_uv[k])) < 5.0
    assert np.hypot(*(got.connector_uv - scene.connector_uv[k])) < 5.0
