"""Fit the cable pipeline's end confidence (``CONFIDENCE_WEIGHTS``) on the bench's draws.

    python benchmarks/cable_confidence.py [--fit 0-7] [--test 8-15] [--jobs 2]

Every end found in the simulated scenes of ``benchmarks/cable.py`` (all six conditions,
the same draws per seed) gives its cues (:class:`sensorimotor.cable.EndCues`) and whether
it is right (tip and connector within 5 px, direction within 5 degrees). A logistic
model of the cues is fitted by maximum likelihood (with a 1e-3 ridge on the weights) on
the ``--fit`` seeds and scored on the ``--test`` seeds: the area under the ROC curve, and
the share of ends at or above the bench's ``CONFIDENT`` threshold with their success,
for the weights shipped, the weights just fitted and the confidence used before
(the clean share times ``exp(-residual)``, halved for a truncated end). The weights
printed, rounded to two decimals, are what ``CONFIDENCE_WEIGHTS`` holds.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from sensorimotor.cable import (
    CONFIDENCE_WEIGHTS,
    CableOptions,
    EndCues,
    confidence_inputs,
    end_confidence,
    estimate_grasps,
)
from sensorimotor.sim.cables import simulate_cable_scene, true_grasps

_spec = importlib.util.spec_from_file_location("bench_cable", Path(__file__).with_name("cable.py"))
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def collect(seed: int) -> list[tuple[EndCues, bool]]:
    """The cues of every end found in one seed's draws, with whether it is right."""
    opts = CableOptions()
    out = []
    for ci, (scene_opts, count) in enumerate(bench.CONDITIONS.values()):
        rng = np.random.default_rng([seed, ci])
        for _ in range(count):
            scene = simulate_cable_scene(rng, scene_opts)
            truth = true_grasps(scene, opts.grasp.grasp_distance_px)
            result = estimate_grasps(scene.image, opts)
            if not result:
                continue
            pred = np.array([e.end_uv for e in result.ends])
            for j, k in enumerate(bench._match(pred, scene.ends_uv)):
                end = result.ends[j]
                out.append((end.cues, bench.score_end(end, scene, k, truth)[0]))
    return out


def fit(samples: list[tuple[EndCues, bool]]) -> np.ndarray:
    x = np.array([confidence_inputs(c) for c, _ in samples])
    y = np.array([r for _, r in samples], float)

    def nll(w: np.ndarray) -> float:
        z = x @ w
        return float(np.sum(np.logaddexp(0.0, z) - y * z) + 1e-3 * w[1:] @ w[1:])

    return minimize(nll, np.zeros(x.shape[1]), method="BFGS").x


def _old(c: EndCues) -> float:
    return c.clean_share * math.exp(-c.residual_px) * (0.5 if c.truncated else 1.0)


def report(name: str, samples: list[tuple[EndCues, bool]], score,
           keep: float | None = None) -> tuple[str, float]:
    """One line of figures for ``score``: its ROC area and the ends at or above the
    bench's ``CONFIDENT`` (or, given ``keep``, the same share of ends, the most confident:
    a score on another scale compared at equal coverage); and the share kept."""
    conf = np.array([score(c) for c, _ in samples])
    right = np.array([r for _, r in samples], bool)
    if keep is None:
        sure, how = conf >= bench.CONFIDENT, f">= {bench.CONFIDENT}"
    else:
        sure, how = np.zeros(conf.size, bool), "the same share, most confident"
        sure[np.argsort(-conf, kind="stable")[:round(keep * conf.size)]] = True
    return (f"  {name:12s} ROC area {bench.auroc(conf, right):.3f}; {how}: "
            f"{np.count_nonzero(sure)} ends ({100 * sure.mean():.1f} %), "
            f"{100 * right[sure].mean():.2f} % right (all: {100 * right.mean():.2f} %), "
            f"wrong ends left out {np.count_nonzero(~right & ~sure)} of "
            f"{np.count_nonzero(~right)}"), float(sure.mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fit", default="0-7", help="seeds to fit on, e.g. 0-7")
    ap.add_argument("--test", default="8-15", help="seeds to score on, e.g. 8-15")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    fit_seeds, test_seeds = _seeds(a.fit), _seeds(a.test)
    with ProcessPoolExecutor(a.jobs) as pool:
        per_seed = dict(zip(fit_seeds + test_seeds, pool.map(collect, fit_seeds + test_seeds),
                            strict=True))
    train = [s for seed in fit_seeds for s in per_seed[seed]]
    test = [s for seed in test_seeds for s in per_seed[seed]]
    w = np.round(fit(train), 2)
    print(f"fitted on seeds {a.fit} ({len(train)} ends): weights {tuple(w.tolist())}")
    print(f"shipped: {CONFIDENCE_WEIGHTS}")
    for label, samples in ((f"fit seeds {a.fit}", train), (f"test seeds {a.test}", test)):
        print(f"{label} ({len(samples)} ends):")
        line, kept = report("shipped", samples, end_confidence)
        print(line)
        print(report("just fitted", samples, lambda c: end_confidence(c, tuple(w)))[0])
        print(report("before", samples, _old, keep=kept)[0])


if __name__ == "__main__":
    main()
