"""One foot's path: stance (heel rocker, foot flat, heel rise) pinned to the floor, and a
swing with floor clearance, in the coordinates of one walking pass.

Pass coordinates: ``a`` along the direction of progression, ``h`` up from the floor,
``l`` lateral (positive to the subject's right), all mm. The foot is a capsule of
radius ``r`` whose axis runs from the heel centre to the toe centre (length ``axis``);
``pitch`` is the axis' angle above the horizontal (rad, positive = toe up).

Events are exact by construction: heel strike is the instant the heel sphere's lowest
point reaches the floor (heel centre at height ``r``), toe off the instant the toe sphere
leaves it (toe centre rises above ``r``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

# Clearance bump s(1-s)(3-2s), normalised to peak 1: the foot rises fast after toe off,
# peaks at 39 % of swing and comes down to the floor with a non-zero vertical velocity.
_BUMP_PEAK = 0.5281529
# Extra half-height margin (as sin of a pitch) keeping the smooth |sin(pitch)| bound.
_SOFT_ABS = math.sin(math.radians(12.0))
# Heel rise pitch ~ s**power (s: 0 at heel rise, 1 at toe off): slow at first, fast at
# push-off, as the foot pitch of the lab trials (shared/data/real-gait, ktk_walk_cgm21).
HEEL_RISE_POWER = 2.0
# Swing pitch passes through neutral (0) at this fraction of the swing, rising at this
# multiple of (heel-strike pitch - toe-off pitch) per swing; both read off the lab trials.
SWING_NEUTRAL_AT = 0.72
SWING_NEUTRAL_RATE = 0.9


def smoothstep(s: NDArray[np.float64]) -> NDArray[np.float64]:
    """C1 ramp from 0 (s <= 0) to 1 (s >= 1)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3 - 2 * s)


def _hermite(
    s: NDArray[np.float64], p0: float, p1: float, m0: float, m1: float
) -> NDArray[np.float64]:
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * p0
        + (s3 - 2 * s2 + s) * m0
        + (-2 * s3 + 3 * s2) * p1
        + (s3 - s2) * m1
    )


def swing_pitch(
    s: NDArray[np.float64], p0: float, p1: float, m0: float, m1: float
) -> NDArray[np.float64]:
    """Foot pitch over the swing (s from 0 at toe off to 1 at heel strike), rad.

    Two cubic Hermite pieces through neutral at ``SWING_NEUTRAL_AT``: the foot keeps
    plantarflexing briefly after toe off (rate ``m0``, per unit s), comes up to neutral
    by late swing and reaches ``p1`` with the heel rocker's rate ``m1``, so the ankle
    stays near neutral in swing as in the lab trials.
    """
    sv = SWING_NEUTRAL_AT
    mv = SWING_NEUTRAL_RATE * (p1 - p0)
    first = _hermite(s / sv, p0, 0.0, m0 * sv, mv * sv)
    second = _hermite((s - sv) / (1 - sv), 0.0, p1, mv * (1 - sv), m1 * (1 - sv))
    return np.where(s < sv, first, second)


@dataclass(frozen=True)
class FootGeometry:
    r_mm: float
    axis_mm: float


@dataclass(frozen=True)
class Stance:
    """Contact from heel strike ``t_hs`` (None: already standing flat) to toe off ``t_to``
    (None: stays flat), heel centre at ``a_mm`` while flat."""

    t0: float
    t1: float
    a_mm: float
    l_mm: float
    t_hs: float | None
    t_flat: float
    t_rise: float
    t_to: float | None
    hs_pitch: float
    to_pitch: float

    def state(
        self, t: NDArray[np.float64], g: FootGeometry
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Heel centre (a, h) and pitch at times ``t`` inside the stance."""
        pitch = np.zeros_like(t)
        if self.t_hs is not None and self.t_flat > self.t_hs:
            s = np.clip((t - self.t_hs) / (self.t_flat - self.t_hs), 0.0, 1.0)
            rock = t < self.t_flat
            pitch = np.where(rock, self.hs_pitch * (1 - s) ** 2, pitch)
        if self.t_to is not None:
            s = np.clip((t - self.t_rise) / (self.t_to - self.t_rise), 0.0, 1.0)
            rise = t > self.t_rise
            pitch = np.where(rise, -self.to_pitch * s**HEEL_RISE_POWER, pitch)
        a = np.full_like(t, self.a_mm)
        h = np.full_like(t, g.r_mm)
        # During heel rise the toe centre stays put and the heel lifts around it.
        rising = pitch < 0
        toe_a = self.a_mm + g.axis_mm
        a = np.where(rising, toe_a - g.axis_mm * np.cos(pitch), a)
        h = np.where(rising, g.r_mm - g.axis_mm * np.sin(pitch), h)
        return a, h, pitch

    def pitch_rate_at_toe_off(self) -> float:
        assert self.t_to is not None
        return -HEEL_RISE_POWER * self.to_pitch / (self.t_to - self.t_rise)

    def pitch_rate_at_heel_strike(self) -> float:
        assert self.t_hs is not None
        if self.t_flat <= self.t_hs:
            return 0.0
        return -2 * self.hs_pitch / (self.t_flat - self.t_hs)


@dataclass(frozen=True)
class Swing:
    """Flight from toe off (``t0``) to heel strike (``t1``).

    The foot's mid point moves along a cubic Hermite path matching the stance rotation
    rates at both ends; its height keeps the lowest point of the capsule at
    ``lift_mm * bump(s)`` or more above the floor (equal at the ends).
    """

    t0: float
    t1: float
    toe_a0_mm: float
    heel_a1_mm: float
    l0_mm: float
    l1_mm: float
    pitch0: float
    pitch1: float
    rate0: float
    rate1: float
    lift_mm: float
    circumduction_mm: float

    def state(
        self, t: NDArray[np.float64], g: FootGeometry, lift_mm: float | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Heel centre (a, h), pitch and lateral position at times ``t``."""
        lift = self.lift_mm if lift_mm is None else lift_mm
        dur = self.t1 - self.t0
        s = np.clip((t - self.t0) / dur, 0.0, 1.0)
        half = g.axis_mm / 2
        b0, b1 = self.pitch0, self.pitch1
        pitch = swing_pitch(s, b0, b1, self.rate0 * dur, self.rate1 * dur)
        m0 = self.toe_a0_mm - half * math.cos(b0)
        m1 = self.heel_a1_mm + half * math.cos(b1)
        v0 = half * math.sin(b0) * self.rate0 * dur
        v1 = -half * math.sin(b1) * self.rate1 * dur
        mid_a = _hermite(s, m0, m1, v0, v1)
        soft = _SOFT_ABS * 4 * s * (1 - s)
        g_abs = np.sqrt(np.sin(pitch) ** 2 + soft**2)
        bump = s * (1 - s) * (3 - 2 * s) / _BUMP_PEAK
        mid_h = g.r_mm + half * g_abs + lift * bump
        heel_a = mid_a - half * np.cos(pitch)
        heel_h = mid_h - half * np.sin(pitch)
        lat = self.l0_mm + (self.l1_mm - self.l0_mm) * smoothstep(s)
        lat = lat + self.circumduction_mm * np.sin(np.pi * s)
        return heel_a, heel_h, pitch, lat
