"""Segmentation fixes of the cable pipeline, each on a hand-made image that failed before."""

import numpy as np
import pytest

from sensorimotor.cable import SegmentOptions, segment_cable
from sensorimotor.cable.segment import _background_model, binarize, score_image, table_gaps
from sensorimotor.sim.cables import render_cable

GREEN_TABLE = (95, 135, 80)  # BGR
DARK_CABLE = (35, 35, 35)
MAGENTA = (230, 60, 230)  # brighter than the table in blue and red, darker in green


def _hairpin(gap_px: float, width_px: float = 8.0) -> np.ndarray:
    """Two parallel strands ``gap_px`` apart (edge to edge), joined by a half circle."""
    r = (gap_px + width_px) / 2.0
    top = np.stack([np.linspace(520.0, 200.0, 200), np.full(200, 240.0 - r)], axis=1)
    a = np.linspace(-np.pi / 2.0, -3.0 * np.pi / 2.0, 60)
    bend = np.stack([200.0 + r * np.cos(a), 240.0 + r * np.sin(a)], axis=1)
    bottom = np.stack([np.linspace(200.0, 520.0, 200), np.full(200, 240.0 + r)], axis=1)
    return np.concatenate([top, bend[1:], bottom[1:]])


def _dark_hairpin_beside_a_magenta_box(gap_px: float) -> tuple[np.ndarray, np.ndarray,
                                                                np.ndarray]:
    """The picture, the cable's mask and the table between the strands."""
    image, mask = render_cable(_hairpin(gap_px), 8.0, cable_colour=DARK_CABLE,
                               table_colour=GREEN_TABLE)
    image[60:111, 60:111] = MAGENTA  # wins the blue and red channels for "bright"
    noisy = image + np.random.default_rng(0).normal(0.0, 2.0, image.shape)
    image = np.clip(noisy, 0, 255).astype(np.uint8)
    r = (gap_px + 8.0) / 2.0
    between = np.zeros_like(mask)
    between[int(240 - r + 6):int(240 + r - 6) + 1, 220:520] = True
    return image, mask, between


@pytest.mark.parametrize("gap_px", [10.0, 14.0])
def test_the_table_between_two_close_strands_is_not_taken_for_cable(gap_px):
    # a dark cable whose blue and red channels a bright magenta box won for the bright
    # polarity: between its two strands no opening element fits, the model takes the
    # strands' level there, and the green table between them stood out as cable (the
    # whole gap in the mask, a hairpin read as one wide strip); a model closed once
    # more with a larger element is the table there again, and the gap is left out
    image, mask, between = _dark_hairpin_beside_a_magenta_box(gap_px)
    seg = segment_cable(image)
    assert seg and seg.method == "background"
    assert (seg.mask & between).sum() / between.sum() < 0.01
    assert (seg.mask & mask).sum() / mask.sum() > 0.98  # the strands are all kept
    plain = segment_cable(image, SegmentOptions(gap_share=0.0))
    assert (plain.mask & between).sum() / between.sum() > 0.9


def test_table_gaps_finds_the_gap_only():
    image, mask, between = _dark_hairpin_beside_a_magenta_box(14.0)
    opts = SegmentOptions()
    parts = _background_model(image, opts.background_scale, opts.background_kernel_per_px,
                              False)
    binary, refusal = binarize(image, "background", opts, score_image(image, "background",
                                                                      opts))
    assert refusal is None
    found = table_gaps(image, binary, parts)
    assert found is not None
    (u0, v0, w, h), where = found
    gaps = np.zeros_like(mask)
    gaps[v0:v0 + h, u0:u0 + w] = where
    assert (gaps & between).sum() / between.sum() > 0.95
    assert not (gaps & mask).any()  # never a pixel of the cable itself


def test_a_picture_without_gaps_keeps_its_mask_bit_for_bit():
    # a yellow S on a blue-grey table: no channel of the other polarity, nothing
    # removed
    u = np.linspace(60.0, 580.0, 300)
    centerline = np.stack([u, 240.0 + 80.0 * np.sin((u - 60.0) / 520.0 * 2.0 * np.pi)],
                          axis=1)
    image, _ = render_cable(centerline, 8.0, cable_colour=(200, 200, 60),
                            table_colour=(120, 140, 160))
    image = np.clip(image + np.random.default_rng(1).normal(0.0, 2.0, image.shape), 0,
                    255).astype(np.uint8)
    seg = segment_cable(image)
    plain = segment_cable(image, SegmentOptions(gap_share=0.0))
    np.testing.assert_array_equal(seg.mask, plain.mask)


def test_gap_options_are_checked():
    with pytest.raises(ValueError, match="gap_share"):
        SegmentOptions(gap_share=1.5)
    with pytest.raises(ValueError, match="gap_element_factor"):
        SegmentOptions(gap_element_factor=0.5)
