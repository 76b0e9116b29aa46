"""Sagittal gait profile: gait variable scores (GVS) and gait profile score (GPS), Baker 2009.

Baker R, McGinley JL, Schwartz MH, et al. The Gait Profile Score and Movement Analysis Profile.
Gait Posture 2009;30:265-269. For one stride, the GVS of a variable is the RMS over the cycle
(51 points at 2 %) of the difference between the stride's curve and the normative mean; a side's
GVS is the mean over its strides; the GPS is the RMS of the GVS over the variables. Ours uses
only the three sagittal angles (hip, knee, ankle), so it is a *sagittal* GPS and is not comparable
in value with Baker's nine-variable GPS.

The normative reference is ``data/normative_sagittal_adult.json`` (its ``citation`` and
``approximation`` fields say what it is and is not).
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import NDArray

NORMATIVE_FILE = "normative_sagittal_adult.json"


@lru_cache(maxsize=1)
def normative_reference() -> dict[str, Any]:
    """The normative reference (parsed JSON; do not modify the returned dict)."""
    text = resources.files("telegait.gait").joinpath("data", NORMATIVE_FILE).read_text("utf-8")
    return json.loads(text)


def normative_mean_deg(angle: str) -> NDArray[np.float64]:
    """Normative mean curve of ``angle`` at 0, 2, ..., 100 % of the cycle, shape (51,), deg."""
    angles = normative_reference()["angles"]
    if angle not in angles:
        raise ValueError(f"angle must be one of {sorted(angles)}, got {angle!r}")
    return np.asarray(angles[angle]["mean_deg"], dtype=np.float64)


def gait_variable_score_deg(curves_deg: NDArray[np.float64], angle: str) -> float:
    """GVS of one variable: mean over strides of the RMS difference to the norm, deg.

    Parameters
    ----------
    curves_deg : ndarray of shape (S, 51)
        Cycle-normalised curves of S strides.
    angle : str
        ``"hip_flexion"``, ``"knee_flexion"`` or ``"ankle_dorsiflexion"``.

    Examples
    --------
    >>> norm = normative_mean_deg("knee_flexion")
    >>> gait_variable_score_deg(np.stack([norm + 3.0, norm - 3.0]), "knee_flexion")
    3.0
    """
    c = np.asarray(curves_deg, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 51 or c.shape[0] == 0:
        raise ValueError(f"curves_deg must have shape (S, 51) with S >= 1, got {c.shape}")
    diff = c - normative_mean_deg(angle)
    return float(np.mean(np.sqrt(np.mean(diff**2, axis=1))))


def gait_profile_score_deg(gvs_deg: list[float]) -> float:
    """GPS: RMS of gait variable scores, deg.

    Examples
    --------
    >>> gait_profile_score_deg([3.0, 4.0])
    3.5355339059327378
    """
    if not gvs_deg:
        raise ValueError("gvs_deg must not be empty")
    return float(np.sqrt(np.mean(np.square(gvs_deg))))
