"""Resampling marker trajectories from 30 fps to 100 Hz (paper Sec. IV-C).

The paper resamples with "the same curve interpolation" as the gap filling. We use the
piecewise cubic Bezier through the samples whose inner control points come from the
neighbouring samples (velocities by central differences on the possibly jittered time stamps,
i.e. a Catmull-Rom / cubic Hermite spline written in Bezier form). It passes through every
sample, so nothing is smoothed; runs separated by unfilled gaps are resampled separately and the
gap stays NaN.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicHermiteSpline

from telegait.gait.gaps import find_gaps


def uniform_times(t_s: NDArray[np.float64], rate_hz: float) -> NDArray[np.float64]:
    """Times ``k / rate_hz`` covering ``[t_s[0], t_s[-1]]``, shape (K,).

    Examples
    --------
    >>> uniform_times(np.array([0.005, 0.03]), 100.0).tolist()
    [0.01, 0.02, 0.03]
    """
    k0 = int(np.ceil(t_s[0] * rate_hz - 1e-9))
    k1 = int(np.floor(t_s[-1] * rate_hz + 1e-9))
    return np.arange(k0, k1 + 1) / rate_hz


def resample(
    t_s: NDArray[np.float64],
    x: NDArray[np.float64],
    rate_hz: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Resample trajectories onto a uniform grid with piecewise cubic Bezier curves.

    Parameters
    ----------
    t_s : ndarray of shape (F,)
        Strictly increasing sample times, s.
    x : ndarray of shape (F, M, D)
        Samples; a (frame, channel) is missing when any of its D values is NaN.
    rate_hz : float
        Output rate, Hz.

    Returns
    -------
    t_out_s : ndarray of shape (K,)
    x_out : ndarray of shape (K, M, D)
        NaN outside runs of at least two valid samples.

    Examples
    --------
    >>> t = np.array([0.0, 0.1, 0.2, 0.3])
    >>> _, y = resample(t, (t ** 2)[:, None, None], 20.0)
    >>> y[:, 0, 0].round(4).tolist()
    [0.0, 0.0025, 0.01, 0.0225, 0.04, 0.0625, 0.09]
    """
    t_s = np.asarray(t_s, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 3 or x.shape[0] != t_s.size:
        raise ValueError(f"x must have shape (F, M, D) with F = len(t_s), got {x.shape}")
    if rate_hz <= 0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    t_out = uniform_times(t_s, rate_hz)
    out = np.full((t_out.size, x.shape[1], x.shape[2]), np.nan)
    for m in range(x.shape[1]):
        valid = np.all(np.isfinite(x[:, m]), axis=1)
        for a, b in find_gaps(valid):
            if b - a < 2:
                continue
            tt, xx = t_s[a:b], x[a:b, m]
            dxdt = np.gradient(xx, tt, axis=0, edge_order=2 if b - a > 2 else 1)
            sel = (t_out >= tt[0] - 1e-12) & (t_out <= tt[-1] + 1e-12)
            out[sel, m] = CubicHermiteSpline(tt, xx, dxdt, axis=0)(t_out[sel])
    return t_out, out
