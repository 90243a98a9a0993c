"""A bare table under strong light or a shadow is "no cable found": the blobs Otsu cuts
out of a table's clouding or a shadow's rim can stand out from it as much as a cable,
but their outlines rise over many pixels, where an object's edge is a step blurred by
the optics."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from sensorimotor.cable import (
    CableOptions,
    NoCable,
    SegmentOptions,
    edge_sharpness,
    estimate_grasps,
    segment_cable,
)
from sensorimotor.sim.cables import CableSceneOptions, simulate_cable_scene, simulate_table_scene


def _blurred_bar(sigma: float) -> tuple[np.ndarray, np.ndarray]:
    image = np.full((200, 300), 50.0)
    image[80:120, 50:250] = 150.0
    if sigma:
        image = cv2.GaussianBlur(image, (0, 0), sigma)
    grey = np.round(image).astype(np.uint8)
    contour = cv2.findContours((grey > 100).astype(np.uint8), cv2.RETR_EXTERNAL,
                               cv2.CHAIN_APPROX_NONE)[0][0].reshape(-1, 2)
    return grey, contour


@pytest.mark.parametrize(("sigma", "expected"), [(0.0, 0.5), (1.0, 0.32), (2.0, 0.19),
                                                 (3.0, 0.13)])
def test_a_step_blurred_by_sigma_reads_its_slope(sigma, expected):
    # the steepest slope of a step of 100 levels blurred by a Gaussian of sigma px is
    # 100 / (sigma sqrt(2 pi)), read by Sobel's two-pixel difference: erf(1 / (sigma
    # sqrt 2)) / 2 of the step
    grey, contour = _blurred_bar(sigma)
    assert edge_sharpness(grey, contour, 100.0) == pytest.approx(expected, abs=0.015)


def test_no_outline_or_no_step_reads_infinite():
    grey, contour = _blurred_bar(1.0)
    assert edge_sharpness(grey, contour[:0], 100.0) == np.inf
    assert edge_sharpness(grey, contour, 0.5) == np.inf


# the bench's draws of bare tables (benchmarks/cable.py: seed 0, condition index + 100)
# on which the texture check alone still found a cable
@pytest.mark.parametrize(("lighting", "condition", "images"),
                         [("high", 102, (1, 9, 16)), ("shadow", 104, (8, 14, 28))])
def test_soft_outlines_on_bare_tables_are_no_cable(lighting, condition, images):
    rng = np.random.default_rng([0, condition])
    tables = [simulate_table_scene(rng, CableSceneOptions(lighting=lighting))
              for _ in range(max(images) + 1)]
    off = CableOptions(segment=SegmentOptions(min_edge_sharpness=0.0))
    for i in images:
        assert estimate_grasps(tables[i], off), "the check is what refuses them"
        result = estimate_grasps(tables[i])
        assert isinstance(result, NoCable)
        assert "edge sharpness" in result.reason


def test_cables_blurred_up_to_two_pixels_are_kept():
    rng = np.random.default_rng([5, 20])
    for _ in range(8):
        scene = simulate_cable_scene(rng, CableSceneOptions(blur_sigma=(1.5, 2.0)))
        assert estimate_grasps(scene.image)


def test_the_least_sharpness_scales_down_in_larger_pictures():
    # a cable drawn at twice the size, blur and all: its outline is half as steep
    rng = np.random.default_rng([5, 21])
    scene = simulate_cable_scene(rng, CableSceneOptions(blur_sigma=(1.5, 1.5)))
    large = cv2.resize(scene.image, None, fx=2, fy=2, interpolation=cv2.INTER_CUBIC)
    assert segment_cable(large)


@pytest.mark.parametrize("value", [-0.1, float("nan")])
def test_a_negative_or_nan_sharpness_is_refused(value):
    with pytest.raises(ValueError, match="min_edge_sharpness"):
        SegmentOptions(min_edge_sharpness=value)
