"""The tracking pictures are written and show something."""

from __future__ import annotations

import cv2
import numpy as np

from sensorimotor.viz.tracking import draw_overlay, plot_hit_convergence, save_overlays


def test_convergence_plot_and_overlay(tmp_path):
    t = np.linspace(0.0, 0.3, 20)
    hit = np.c_[0.05 + 0.02 * np.exp(-10 * t), -0.03 + 0.01 * np.exp(-10 * t)]
    cov = np.array([np.eye(2) * (0.02 * np.exp(-5 * tt)) ** 2 for tt in t])
    series = [{"t": t, "hit": hit, "cov": cov, "truth": np.array([0.05, -0.03]),
               "t_impact": 0.35, "label": "test"},
              {"t": np.zeros(0), "hit": np.zeros((0, 2)), "cov": np.zeros((0, 2, 2)),
               "truth": np.zeros(2), "t_impact": 0.3, "label": "empty"}]
    p = plot_hit_convergence(tmp_path / "c.png", series, title="x")
    img = cv2.imread(str(p))
    assert img is not None and img.shape[0] > 300 and img.std() > 10
    frame = np.full((48, 64, 3), 100, np.uint8)
    over = draw_overlay(frame, np.array([[10.0, 10.0]]), [np.array([[0, 0], [30, 20.0]])],
                        np.array([[40.0, 30.0]]), [(5, 5, 20, 20)], label="cam")
    assert (over != frame).any() and (frame == 100).all()
    p2 = save_overlays(tmp_path / "o.png", [over, over[:40]])
    assert cv2.imread(str(p2)).shape == (48, 136, 3)
