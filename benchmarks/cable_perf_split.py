"""Where the cable pipeline's warm time goes, by library: a Linux ``perf`` sample of it.

    python benchmarks/cable_perf_split.py [--seconds 16] [--rounds 3] [--seed 0]

The bench's 30 speed images (``np.random.default_rng([seed, 99])``, OpenCV on one thread)
are run through :func:`~sensorimotor.cable.estimate_grasps` twice to warm every kernel and
cache; then ``perf record`` samples this process (at 1999 Hz) while it runs them over and
over for ``--seconds``, and ``perf report --sort dso`` divides the samples by shared
object: ``libpython`` is the interpreter (the Python between the kernels), ``[JIT]`` the
Numba kernels, ``cv2`` OpenCV, ``_multiarray_umath`` NumPy. Each round prints the median
time per image while sampled (``perf`` itself slows it a little) and the shares; the
shares, not the times, are the figure.

Needs ``perf`` (Debian's ``linux-perf``) and leave to sample one's own processes
(``kernel.perf_event_paranoid`` of 2 or less); the script says so where either is missing.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from sensorimotor.cable import estimate_grasps
from sensorimotor.sim.cables import simulate_cable_scene

# the libraries named in the table, in this order (the rest are summed as "other")
_NAMES = {"libpython": "Python interpreter", "[JIT]": "Numba kernels", "cv2": "OpenCV",
          "_multiarray_umath": "NumPy", "libc.so": "libc (copies, allocation)",
          "_dispatcher": "Numba dispatch", "libm.so": "libm"}


def _shares(report: str) -> dict[str, float]:
    """The percentage of samples per library in ``perf report --sort dso --stdio``."""
    shares = dict.fromkeys([*_NAMES.values(), "other"], 0.0)
    for line in report.splitlines():
        parts = line.split()
        if len(parts) < 2 or not parts[0].endswith("%"):  # (headers, blank lines)
            continue
        share = float(parts[0].rstrip("%"))
        name = next((v for k, v in _NAMES.items() if k in line), "other")
        shares[name] += share
    return shares


def _one_round(scenes: list, seconds: float, out: Path) -> tuple[float, dict[str, float]]:
    perf = subprocess.Popen(["perf", "record", "-q", "-F", "1999", "-p", str(os.getpid()),
                             "-o", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    time.sleep(0.5)  # (perf attaches)
    if perf.poll() is not None:
        raise SystemExit("perf record failed: " + perf.stderr.read().decode().strip())
    times = []
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        for scene in scenes:
            t0 = time.perf_counter()
            estimate_grasps(scene.image)
            times.append(time.perf_counter() - t0)
    perf.send_signal(signal.SIGINT)
    perf.wait(timeout=60)
    report = subprocess.run(["perf", "report", "-i", str(out), "--sort", "dso", "--stdio"],
                            capture_output=True, text=True, check=True).stdout
    return float(np.median(times)) * 1e3, _shares(report)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=16.0, help="sampled time a round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0, help="the bench's seed")
    args = parser.parse_args(argv)
    if shutil.which("perf") is None:
        print("perf not found (Debian: apt install linux-perf)", file=sys.stderr)
        return 2
    cv2.setNumThreads(1)
    rng = np.random.default_rng([args.seed, 99])
    scenes = [simulate_cable_scene(rng) for _ in range(30)]
    for _ in range(2):
        for scene in scenes:
            estimate_grasps(scene.image)
    with tempfile.TemporaryDirectory() as tmp:
        rows = [_one_round(scenes, args.seconds, Path(tmp) / f"perf{r}.data")
                for r in range(args.rounds)]
    names = list(rows[0][1])
    print("| round | ms per image (sampled) | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 2) + "|")
    for r, (ms, shares) in enumerate(rows):
        print(f"| {r + 1} | {ms:.2f} | " + " | ".join(f"{shares[n]:.1f} %" for n in names)
              + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
