"""Constant-velocity Kalman filters for the labelled markers (Alg. 5 step 1, [34]).

Each marker has position and velocity on three independent axes with the same noise, so one
2x2 covariance ``P`` per marker serves all three axes. Symbols (textbook): state
``x = (p, v)`` per axis, ``F = [[1, dt], [0, 1]]``, white-noise acceleration ``q`` (mm/s^2),
``Q = q^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]``, measurement ``H = [1, 0]`` with noise ``R``
(mm). Pure functions: they return new arrays.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def predict(
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    cov: NDArray[np.float64],
    dt_s: float,
    accel_sd_mm_s2: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """One prediction step for M markers.

    Parameters
    ----------
    pos, vel : ndarray of shape (M, 3)
        mm and mm/s.
    cov : ndarray of shape (M, 2, 2)
        Covariance of (p, v) per axis.
    dt_s : float
    accel_sd_mm_s2 : float
        ``q``.

    Returns
    -------
    pos, vel, cov

    Examples
    --------
    >>> p, v, c = predict(np.zeros((1, 3)), np.ones((1, 3)), np.zeros((1, 2, 2)), 0.5, 0.0)
    >>> p.tolist()
    [[0.5, 0.5, 0.5]]
    """
    f = np.array([[1.0, dt_s], [0.0, 1.0]])
    q = accel_sd_mm_s2**2 * np.array(
        [[dt_s**4 / 4, dt_s**3 / 2], [dt_s**3 / 2, dt_s**2]], dtype=np.float64
    )
    return pos + vel * dt_s, vel.copy(), f @ cov @ f.T + q


def update(
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    cov: NDArray[np.float64],
    z: NDArray[np.float64],
    measurement_sd_mm: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Measurement update of M markers with measured positions ``z`` (M, 3)."""
    s = cov[:, 0, 0] + measurement_sd_mm**2
    k = cov[:, :, 0] / s[:, None]  # (M, 2) gain, same for each axis
    innov = z - pos
    pos = pos + k[:, 0:1] * innov
    vel = vel + k[:, 1:2] * innov
    cov = cov - k[:, :, None] * cov[:, 0:1, :]
    return pos, vel, cov


def initial_covariance(n: int, pos_sd_mm: float, vel_sd_mm_s: float) -> NDArray[np.float64]:
    """Diagonal starting covariance for ``n`` new tracks."""
    c = np.zeros((n, 2, 2))
    c[:, 0, 0] = pos_sd_mm**2
    c[:, 1, 1] = vel_sd_mm_s**2
    return c
