"""A plug split along its axis by a lighter middle stripe: its mask holds two prongs with
a slit between them from the far face in, the march along the axis stops where the slit
begins, and the plug read half its length short, as a bare end. Past a slit, each prong
is marched instead and the face put half way between their ends."""

from __future__ import annotations

import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.cable.grasp import _march_mask, _past_slit


def _plug_mask(slit: bool, strand_gap: int | None = None) -> np.ndarray:
    """A 12 px cable along +u to u = 100, a 24 px wide plug from there to u = 119, and
    (``slit``) a 3 px slit along its axis from u = 108 to its face; ``strand_gap``: a
    strand across, that far past the face."""
    mask = np.zeros((100, 200), dtype=bool)
    mask[44:56, :100] = True
    mask[38:62, 100:120] = True
    if slit:
        mask[49:52, 108:120] = False
    if strand_gap is not None:
        mask[:, 120 + strand_gap:132 + strand_gap] = True
    return mask


def test_the_prongs_past_a_slit_reach_the_face():
    mask = _plug_mask(slit=True)
    base, axis = np.array([100.0, 50.0]), np.array([1.0, 0.0])
    reach = _march_mask(mask, base, axis, 60.0)
    assert 7.0 <= reach <= 8.0  # stopped at the slit
    out = _past_slit(mask, None, base, axis, reach, 60.0, 12.0)
    assert out is not None and abs(out - 19.25) < 0.01  # (the march's last half step)


def test_a_plain_face_or_a_gap_before_a_strand_is_no_slit():
    base, axis = np.array([100.0, 50.0]), np.array([1.0, 0.0])
    for mask in (_plug_mask(slit=False), _plug_mask(slit=False, strand_gap=3)):
        reach = _march_mask(mask, base, axis, 60.0)
        assert 19.0 <= reach <= 20.0
        assert _past_slit(mask, None, base, axis, reach, 60.0, 12.0) is None
    # a slit whose prongs run on into a strand beyond reach too far: not a plug's face
    mask = _plug_mask(slit=True)
    mask[:, 120:150] = True
    mask[49:52, 108:150] = False
    reach = _march_mask(mask, base, axis, 60.0)
    assert _past_slit(mask, None, base, axis, reach, 60.0, 12.0) is None


def test_the_bench_plug_with_a_light_stripe(bench_cable_scene, end_near):
    # bench draw, normal light (condition 0), seed 14, image 27: a dark plug with a grey
    # middle stripe on a green cable; the slit ran 7 px in from the face, the plug read
    # 8 px long against 14 (a bare end), then as a strand the tip butts against
    scene = bench_cable_scene(14, 0, 27, "normal")
    k = int(np.argmin(np.hypot(*(scene.ends_uv - (407.2, 244.2)).T)))
    end = end_near(estimate_grasps(scene.image), scene.ends_uv[k])
    assert end.has_connector
    assert np.hypot(*(end.connector_uv - scene.connector_uv[k])) < 5.0
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
