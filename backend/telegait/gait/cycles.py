"""Gait-cycle normalisation (0-100 % from heel strike to heel strike) and range of motion."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

CYCLE_PCT = np.linspace(0.0, 100.0, 51)
"""The normalised cycle: 0, 2, ..., 100 % (the 2 % steps of Baker et al. 2009)."""


def normalise_cycle(
    t_s: NDArray[np.float64], y: NDArray[np.float64], hs_s: float, next_hs_s: float
) -> NDArray[np.float64] | None:
    """A curve over one stride resampled at :data:`CYCLE_PCT` (linear interpolation).

    Parameters
    ----------
    t_s : ndarray of shape (K,)
    y : ndarray of shape (K,)
    hs_s, next_hs_s : float
        The stride's heel strikes, s.

    Returns
    -------
    ndarray of shape (51,) or None
        None when the stride is not covered by finite samples.

    Examples
    --------
    >>> t = np.linspace(0, 2, 201)
    >>> normalise_cycle(t, t, 0.5, 1.5)[[0, 25, 50]].tolist()
    [0.5, 1.0, 1.5]
    """
    if not next_hs_s > hs_s:
        raise ValueError(f"next_hs_s ({next_hs_s}) must follow hs_s ({hs_s})")
    tq = hs_s + CYCLE_PCT / 100.0 * (next_hs_s - hs_s)
    if tq[0] < t_s[0] or tq[-1] > t_s[-1]:
        return None
    i0 = max(0, int(np.searchsorted(t_s, hs_s)) - 1)
    i1 = min(t_s.size, int(np.searchsorted(t_s, next_hs_s)) + 1)
    if not np.all(np.isfinite(y[i0:i1])):
        return None
    return np.interp(tq, t_s, y)


def range_of_motion_deg(curve_deg: NDArray[np.float64]) -> float:
    """Range of motion of one cycle (max - min), degrees."""
    return float(np.max(curve_deg) - np.min(curve_deg))
