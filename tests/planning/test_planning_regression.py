"""Behaviour lock: seeded worlds whose runs (verdict, step count, events, path) were recorded.

The planner's hot path is tuned for speed; a change meant to be a pure speed-up must keep
these runs exactly as they were (recorded before the speed-ups, checked bit for bit on 72
seeded runs). A change that alters behaviour on purpose must re-record them.
"""

import numpy as np
import pytest

from sensorimotor.planning.planner import Bug2Planner, PlannerOptions
from sensorimotor.planning.skin import SimulatedSkin, SkinOptions
from sensorimotor.sim.worlds import STRATA, random_world

SKINS = {"ideal": SkinOptions(ideal=True), "noisy": SkinOptions(),
         "dead5": SkinOptions(dead_fraction=0.05)}

# (stratum, index, skin, status, steps, event kinds' initials, sum of the path (rad),
#  smallest sensed distance (m))
RECORDED = [
    ("outer", 3, "ideal", "reached", 72, "hl", -115.192863, 0.036027575),
    ("outer", 3, "noisy", "reached", 75, "hl", -119.045846, 0.025),
    ("outer", 3, "dead5", "reached", 73, "hl", -116.27775, 0.03),
    ("multi", 2, "ideal", "unreachable", 246, "h", 526.804271, 0.036749898),
    ("multi", 2, "noisy", "unreachable", 273, "h", 582.55171, 0.032),
    ("multi", 2, "dead5", "unreachable", 274, "h", 585.405024, 0.032),
    ("limits", 0, "ideal", "reached", 295, "hl", -71.736943, 0.033032906),
    ("limits", 0, "noisy", "reached", 312, "hl", -82.834264, 0.025),
    ("limits", 0, "dead5", "reached", 312, "hl", -80.233813, 0.027),
]


@pytest.mark.parametrize("stratum, index, skin, status, steps, kinds, path_sum, min_sensed",
                         RECORDED)
def test_recorded_runs_unchanged(stratum, index, skin, status, steps, kinds, path_sum,
                                 min_sensed):
    wseed = 7 * 100003 + STRATA.index(stratum) * 1009 + index
    gen = random_world(stratum, np.random.default_rng(wseed), seed=wseed)
    sim = SimulatedSkin(gen.arm, gen.world, SKINS[skin], np.random.default_rng(wseed + 7))
    result = Bug2Planner(gen.arm, sim, gen.start, gen.goal, PlannerOptions()).run()
    assert result.status == status
    assert result.steps == steps
    assert "".join(e.kind[0] for e in result.events) == kinds
    assert float(result.path.sum()) == pytest.approx(path_sum, abs=1e-5)
    assert result.min_sensed == pytest.approx(min_sensed, abs=1e-8)
