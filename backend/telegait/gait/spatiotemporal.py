"""Steps, strides, stance, swing, double support and the eight gait phases (Sec. IV-C).

Definitions (docs/gait.md):

* A stride of side X runs from a heel strike HS_i of X to its next heel strike HS_i+1, with X's
  toe off TO between them and, of the other side, a toe off OT and a heel strike OI.
* TO is the last toe off after OI (when OI is unknown, more than ``GaitParams.min_stance_share``
  of the stride after HS_i) and more than ``GaitParams.min_swing_share`` of the stride before
  HS_i+1: in walking the foot leaves after the other one has landed.
* stance = TO - HS_i, swing = HS_i+1 - TO, both also in % of the stride time;
  initial double support = OT - HS_i, terminal double support = TO - OI, double support = both.
* Stable heel position psi (Fig. 6): the median along ``e_fwd`` of the heel while it is on the
  floor (heel plateau samples slower than ``GaitParams.heel_still_mm_s``). Step length at HS of
  X = psi_X - psi of the other foot's previous stance (its strike ``step_share_min`` to
  ``step_share_max`` stride times before HS_i, else none);
  stride length = psi_X(i+1) - psi_X(i), both along ``e_fwd``.
* Perry's phases as fractions of the stride: IC (instant, 0), LR [HS, OT], MSt [OT, heel rise],
  TSt [heel rise, OI], PSw [OI, TO], ISw [TO, feet adjacent], MSw [feet adjacent, tibia vertical],
  TSw [tibia vertical, HS_i+1]. Heel rise is the heel plateau's end; feet adjacent is when the
  swing ankle passes the stance ankle along ``e_fwd``; tibia vertical is when the swing shank angle
  crosses 0. Without these markers MSt/TSt split single support in half and the swing is split in
  thirds, and the phase says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from telegait.params import GaitParams

PHASES = ("LR", "MSt", "TSt", "PSw", "ISw", "MSw", "TSw")


@dataclass(frozen=True)
class Contact:
    """One foot's stance: heel strike, heel rise and stable heel position (nan if unknown)."""

    hs_s: float
    heel_rise_s: float
    psi_mm: float


@dataclass
class Stride:
    side: str
    pass_index: int
    hs_s: float
    next_hs_s: float
    to_s: float | None = None
    opp_to_s: float | None = None
    opp_hs_s: float | None = None
    values: dict[str, float | None] = field(default_factory=dict)
    phases_pct: dict[str, float] = field(default_factory=dict)
    phase_notes: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)


def stable_position_mm(
    t_s: NDArray[np.float64],
    heel_xyz_mm: NDArray[np.float64],
    start: int,
    stop: int,
    e_fwd: NDArray[np.float64],
    still_mm_s: float | None = None,
) -> float:
    """Paper Fig. 6: the heel's still position along ``e_fwd`` over samples [start, stop), mm.

    ``still_mm_s`` defaults to ``GaitParams.heel_still_mm_s``.
    """
    if still_mm_s is None:
        still_mm_s = GaitParams().heel_still_mm_s
    x = heel_xyz_mm[start:stop] @ e_fwd
    ok = np.isfinite(x)
    if np.count_nonzero(ok) < 2:
        return float("nan")
    speed = np.abs(np.gradient(x[ok], t_s[start:stop][ok]))
    still = x[ok][speed < still_mm_s]
    return float(np.median(still if still.size >= 2 else x[ok]))


def _one(times: NDArray[np.float64], lo: float, hi: float) -> float | None:
    sel = times[(times > lo) & (times < hi)]
    return float(sel[0]) if sel.size == 1 else None


def _last(times: NDArray[np.float64], lo: float, hi: float) -> float | None:
    sel = times[(times > lo) & (times < hi)]
    return float(sel[-1]) if sel.size else None


def _crossing_s(t_s: NDArray[np.float64], y: NDArray[np.float64], lo: float, hi: float) -> float:
    """First upward zero crossing of y in (lo, hi), linearly interpolated; nan if none."""
    sel = np.flatnonzero((t_s >= lo) & (t_s <= hi))
    for i, j in pairwise(sel):
        if np.isfinite(y[i]) and np.isfinite(y[j]) and y[i] < 0 <= y[j]:
            return float(t_s[i] + (t_s[j] - t_s[i]) * (-y[i]) / (y[j] - y[i]))
    return float("nan")


def build_strides(
    side: str,
    pass_index: int,
    contacts: list[Contact],
    to_s: NDArray[np.float64],
    opp_contacts: list[Contact],
    opp_to_s: NDArray[np.float64],
    *,
    t_s: NDArray[np.float64] | None = None,
    ankle_lead_mm: NDArray[np.float64] | None = None,
    shank_rad: NDArray[np.float64] | None = None,
    params: GaitParams | None = None,
) -> list[Stride]:
    """Strides of one side in one pass, with their temporal and spatial values.

    Parameters
    ----------
    side : {"R", "L"}
    pass_index : int
    contacts, opp_contacts : list of Contact
        This side's and the other side's stances inside the pass, in time order.
    to_s, opp_to_s : ndarray
        Toe off times of this and the other side, s.
    t_s : ndarray of shape (K,), optional
        Sample times of ``ankle_lead_mm`` and ``shank_rad``.
    ankle_lead_mm : ndarray of shape (K,), optional
        (this ankle - other ankle) along ``e_fwd``: its upward zero crossing in swing is
        "feet adjacent".
    shank_rad : ndarray of shape (K,), optional
        This side's shank angle: its upward zero crossing in swing is "tibia vertical".
    params : GaitParams, optional
        ``min_stance_share``, ``min_swing_share``, ``step_share_min`` and ``step_share_max``
        (defaults if None).

    Returns
    -------
    list of Stride
        ``values`` holds stride_time_s, stance_s, swing_s, stance_pct, swing_pct,
        initial_double_support_s, terminal_double_support_s, double_support_s,
        double_support_pct, step_length_mm, step_time_s, stride_length_mm, speed_m_s
        (None when an event is missing; ``reasons`` says which).
    """
    params = params or GaitParams()
    strides = []
    opp_hs = np.array([c.hs_s for c in opp_contacts])
    for c0, c1 in pairwise(contacts):
        s = Stride(side, pass_index, c0.hs_s, c1.hs_s)
        s.opp_to_s = _one(opp_to_s, c0.hs_s, c1.hs_s)
        s.opp_hs_s = _one(opp_hs, c0.hs_s, c1.hs_s)
        # A toe plateau may break up during the roll; the foot leaves at the last one's end. In
        # walking it leaves after the other foot has landed (terminal double support; unseen,
        # after min_stance_share of the stride) and swings for more than min_swing_share of the
        # stride: other candidates are not its toe off.
        T = c1.hs_s - c0.hs_s
        lo = c0.hs_s + params.min_stance_share * T if s.opp_hs_s is None else s.opp_hs_s
        s.to_s = _last(to_s, lo, c1.hs_s - params.min_swing_share * T)
        v: dict[str, float | None] = dict.fromkeys(
            (
                "stride_time_s",
                "stance_s",
                "swing_s",
                "stance_pct",
                "swing_pct",
                "initial_double_support_s",
                "terminal_double_support_s",
                "double_support_s",
                "double_support_pct",
                "step_length_mm",
                "step_time_s",
                "stride_length_mm",
                "speed_m_s",
            )
        )
        v["stride_time_s"] = T
        if s.to_s is None:
            s.reasons.append("no toe off of this foot between its heel strikes")
        else:
            v["stance_s"] = s.to_s - c0.hs_s
            v["swing_s"] = c1.hs_s - s.to_s
            v["stance_pct"] = 100.0 * v["stance_s"] / T
            v["swing_pct"] = 100.0 * v["swing_s"] / T
        # The other foot's events give only double support and the phases: without them the
        # stride's own values stand, and the missing ones say why.
        if s.opp_to_s is None or s.opp_hs_s is None or s.to_s is None:
            s.phase_notes.append(
                "the other foot's toe off or heel strike is missing in this "
                "stride: no double support or phases"
            )
        elif not (s.opp_to_s < s.opp_hs_s < s.to_s):
            s.phase_notes.append(
                "events out of order (expected OT < OI < TO): no double support or phases"
            )
        else:
            ids, tds = s.opp_to_s - c0.hs_s, s.to_s - s.opp_hs_s
            v["initial_double_support_s"], v["terminal_double_support_s"] = ids, tds
            v["double_support_s"] = ids + tds
            v["double_support_pct"] = 100.0 * (ids + tds) / T
            _phases(s, c0, T, t_s, ankle_lead_mm, shank_rad)
        # The step into HS_i starts at the other foot's strike between step_share_min and
        # step_share_max stride times before it: a strike outside (a missed or a spurious one)
        # would give a step of the wrong length and time.
        prev = [o for o in opp_contacts if c0.hs_s - params.step_share_max * T < o.hs_s < c0.hs_s]
        if not prev or c0.hs_s - prev[-1].hs_s < params.step_share_min * T:
            s.reasons.append("no previous stance of the other foot in this pass: no step length")
        elif np.isfinite(prev[-1].psi_mm) and np.isfinite(c0.psi_mm):
            v["step_length_mm"] = c0.psi_mm - prev[-1].psi_mm
            v["step_time_s"] = c0.hs_s - prev[-1].hs_s
        else:
            s.reasons.append("heel never still on the floor: no step length")
        if np.isfinite(c0.psi_mm) and np.isfinite(c1.psi_mm):
            v["stride_length_mm"] = c1.psi_mm - c0.psi_mm
            v["speed_m_s"] = v["stride_length_mm"] / 1000.0 / T
        else:
            s.reasons.append("heel never still on the floor: no stride length")
        s.values = v
        strides.append(s)
    return strides


def _phases(
    s: Stride,
    c0: Contact,
    T: float,
    t_s: NDArray[np.float64] | None,
    ankle_lead_mm: NDArray[np.float64] | None,
    shank_rad: NDArray[np.float64] | None,
) -> None:
    """Fill ``s.phases_pct`` with the start of each of Perry's phases, % of the stride."""
    to_s, opp_to_s, opp_hs_s = float(s.to_s), float(s.opp_to_s), float(s.opp_hs_s)
    rise = c0.heel_rise_s
    if not (np.isfinite(rise) and opp_to_s < rise < opp_hs_s):
        rise = 0.5 * (opp_to_s + opp_hs_s)
        s.phase_notes.append("heel rise unknown: MSt/TSt split single support in half")
    adj = tib = float("nan")
    if t_s is not None and ankle_lead_mm is not None:
        adj = _crossing_s(t_s, ankle_lead_mm, to_s, s.next_hs_s)
    if t_s is not None and shank_rad is not None and np.isfinite(adj):
        tib = _crossing_s(t_s, shank_rad, adj, s.next_hs_s)
    swing = s.next_hs_s - to_s
    if not np.isfinite(adj):
        adj = to_s + swing / 3.0
        s.phase_notes.append("feet adjacent unknown: ISw is the first third of swing")
    if not np.isfinite(tib):
        tib = to_s + 2.0 * swing / 3.0
        s.phase_notes.append("tibia vertical unknown: MSw is the second third of swing")
    starts = (c0.hs_s, opp_to_s, rise, opp_hs_s, to_s, adj, tib)
    s.phases_pct = {name: 100.0 * (t - c0.hs_s) / T for name, t in zip(PHASES, starts, strict=True)}
