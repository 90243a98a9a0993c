"""A plug in a shadow's soft rim: the cable behind it is shaded, so it differs from the
lit cable's colour as much as the plug does and the plug's colour run seems to fade out
into a shade; relit to the cable's brightness, the shaded cable is the cable's colour
again and the plug ends in a seam of hue."""

from __future__ import annotations

import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import _hue_seam

CABLE = np.array([222.0, 130.0, 70.0])  # BGR: a blue cable
PLUG = np.array([190.0, 190.0, 190.0])  # a grey plug


def _profile(plug_len: int, shade: np.ndarray) -> np.ndarray:
    colour = np.empty((len(shade), 3))
    colour[:plug_len] = PLUG
    colour[plug_len:] = CABLE
    return colour * shade[:, None]


def test_a_plug_before_a_shaded_cable_ends_at_its_seam():
    shade = np.linspace(0.55, 0.8, 60)  # a shadow's rim across the plug and the cable
    colour = _profile(20, shade)
    assert _hue_seam(colour, CABLE, 0, 35, 45.0, 10.0) == 20


def test_a_shade_drifting_along_a_bare_cable_is_no_seam():
    colour = CABLE * np.linspace(0.4, 1.0, 60)[:, None]
    assert _hue_seam(colour, CABLE, 0, 30, 45.0, 10.0) is None


def test_a_hue_that_fades_out_slowly_is_no_seam():
    t = np.clip((np.arange(60) - 10) / 30.0, 0.0, 1.0)[:, None]  # 30 samples of blend
    colour = (1 - t) * PLUG + t * CABLE
    assert _hue_seam(colour, CABLE, 0, 25, 45.0, 10.0) is None


def test_the_plug_in_a_bench_shadow_is_found(bench_cable_scene, end_near):
    # bench draw: shadow (condition 4), seed 21, image 73, end B: a grey plug in a
    # shadow's rim across a blue cable; its colour run was refused as a shade before
    scene = bench_cable_scene(21, 4, 73, "shadow")
    result = estimate_grasps(scene.image)
    pred = end_near(result, scene.ends_uv[1])
    assert np.hypot(*(pred.end_uv - scene.ends_uv[1])) < 5.0
    assert np.hypot(*(pred.connector_uv - scene.connector_uv[1])) < 5.0


def test_a_hue_that_flickers_along_a_bare_end_is_no_plug():
    # JPEG's halved chroma on a saturated cable's shaded flanks: relit, some samples
    # differ from the cable's colour by 60-80 levels, others by almost nothing
    rng = np.random.default_rng(4)
    colour = np.repeat(CABLE[None, :], 60, axis=0)
    flicker = rng.random(20) < 0.6
    colour[:20][flicker] = PLUG
    assert _hue_seam(colour, CABLE, 0, 20, 33.0, 10.0) is None
