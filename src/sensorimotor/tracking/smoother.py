"""Offline Rauch-Tung-Striebel smoothing of a dart track, keeping the gravity input.

Rauch, Tung and Striebel, "Maximum likelihood estimates of linear dynamic systems",
AIAA J. 3(8), 1965. The backward pass uses the predicted means *with* the control input
``x_{k+1|k} = F x_{k|k} + G g`` (filterpy's ``rts_smoother`` drops ``G g``, which biases a
ballistic track by ``g dt^2 / 2`` per step).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sensorimotor.tracking.kalman import predict

__all__ = ["rts_smooth", "smooth_history"]


def rts_smooth(xs: NDArray[np.float64], Ps: NDArray[np.float64], times: NDArray[np.float64],
               gravity: NDArray[np.float64], q: float, drag_per_m: float = 0.0
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Smooth filtered states.

    Parameters
    ----------
    xs : ndarray of shape (N, 6)
        Filtered (posterior) means at ``times``.
    Ps : ndarray of shape (N, 6, 6)
        Filtered covariances.
    times : ndarray of shape (N,)
        Strictly increasing timestamps [s].
    gravity, q, drag_per_m
        The filter's model (see :func:`~sensorimotor.tracking.kalman.predict`).

    Returns
    -------
    xs_smooth : ndarray of shape (N, 6)
    Ps_smooth : ndarray of shape (N, 6, 6)
    """
    xs = np.asarray(xs, dtype=np.float64)
    Ps = np.asarray(Ps, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64).ravel()
    n = xs.shape[0]
    if xs.shape != (n, 6) or Ps.shape != (n, 6, 6) or times.shape != (n,):
        raise ValueError(f"xs, Ps, times: expected (N, 6), (N, 6, 6), (N,), got "
                         f"{xs.shape}, {Ps.shape}, {times.shape}")
    if n > 1 and not np.all(np.diff(times) > 0):
        raise ValueError("times: must increase strictly")
    xsm, Psm = xs.copy(), Ps.copy()
    for k in range(n - 2, -1, -1):
        dt = float(times[k + 1] - times[k])
        x_pred, P_pred, F = predict(xs[k], Ps[k], dt, gravity, q, drag_per_m)
        C = Ps[k] @ F.T @ np.linalg.pinv(P_pred)
        xsm[k] = xs[k] + C @ (xsm[k + 1] - x_pred)
        Psm[k] = Ps[k] + C @ (Psm[k + 1] - P_pred) @ C.T
    return xsm, Psm


def smooth_history(history, gravity: NDArray[np.float64], q: float, drag_per_m: float = 0.0
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Smooth a trajectory's stored posteriors (``Track.history``: (t, x, P) tuples, kept
    with ``ManagerOptions(keep_history=True)``).

    Returns
    -------
    times (N,), xs (N, 6), Ps (N, 6, 6)
    """
    if not history:
        raise ValueError("history: empty (run the manager with keep_history=True)")
    times = np.array([h[0] for h in history])
    xs = np.array([h[1] for h in history])
    Ps = np.array([h[2] for h in history])
    xsm, Psm = rts_smooth(xs, Ps, times, gravity, q, drag_per_m)
    return times, xsm, Psm
