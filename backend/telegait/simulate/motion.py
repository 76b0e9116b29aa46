"""The subject's motion over a session: footfall plan, pelvis, trunk, arms and legs.

Timeline: a static stand at the walking line's centre facing the first pass' direction,
then walking passes in alternating directions along the line, each ending with the feet
side by side, separated by 180-degree turns on the spot. Within a pass footfalls are
planned along the line (step length, step and swing times per side), the stance foot is
pinned to the floor (:mod:`footpath`), the pelvis moves forward through the mid points
of the footprints with vertical and lateral oscillation and is kept low enough that
neither leg is over-extended, and each leg is solved by two-link inverse kinematics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import PchipInterpolator

from telegait.simulate.body import SIDES, BodyDims, Skeleton
from telegait.simulate.config import GaitConfig, SessionConfig
from telegait.simulate.footpath import FootGeometry, Stance, Swing, smoothstep

UP = np.array([0.0, 1.0, 0.0])
_ROCKER_FRACTION = 0.10  # heel strike to foot flat, of the stride time
_HEEL_RISE_FRACTION = 0.22  # heel rise to toe off, of the stride time
_SETTLE_S = 0.35  # after the closing step, before the turn
_SOFTMIN_MM = 8.0  # smoothness of the pelvis-height limit that keeps legs unextended
_MIN_LIFT_MM = 15.0


class GaitPlanError(ValueError):
    """Raised when gait parameters cannot be walked by the configured body."""


@dataclass(frozen=True)
class Step:
    """A heel strike: time, side, footprint (heel centre, pass coordinates), length."""

    t_hs: float
    t_to: float
    side: str
    a_mm: float
    length_mm: float
    steady: bool


@dataclass
class PassPlan:
    """One walking pass: its direction, world origin of pass coordinates, steps."""

    direction: int
    origin_x_mm: float
    t_start: float
    t_end: float
    steps: list[Step]
    pelvis_a: PchipInterpolator
    phase_t: NDArray[np.float64]
    phase_rad: NDArray[np.float64]
    ramp: tuple[float, float, float, float]
    feet: dict[str, list[Stance | Swing]] = field(default_factory=dict)

    def weight(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """0 when standing, 1 in steady walking (C1 ramps at start and end)."""
        a0, a1, b0, b1 = self.ramp
        return smoothstep((t - a0) / (a1 - a0)) * (1 - smoothstep((t - b0) / (b1 - b0)))

    def phase(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Gait phase (rad): 0 mod 2 pi at right heel strikes, pi at left ones."""
        return np.interp(t, self.phase_t, self.phase_rad)

    def to_world(
        self, a: NDArray[np.float64], h: NDArray[np.float64], lat: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        d = self.direction
        return np.stack([self.origin_x_mm + d * a, h, d * lat], axis=-1)


@dataclass(frozen=True)
class _Stand:
    """Standing still (and turning on the spot) between ``t0`` and ``t1``."""

    t0: float
    t1: float
    pelvis_x_mm: float
    heading0_rad: float
    turn_rad: float


def heading_vectors(psi: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Forward and right unit vectors (T, 3) of headings ``psi`` (0 = +X, pi = -X)."""
    z = np.zeros_like(psi)
    fwd = np.stack([np.cos(psi), z, -np.sin(psi)], axis=-1)
    right = np.stack([np.sin(psi), z, np.cos(psi)], axis=-1)
    return fwd, right


class SessionMotion:
    """Skeleton of the subject at any time of a session (vectorised over time)."""

    def __init__(self, config: SessionConfig, dims: BodyDims) -> None:
        self.config = config
        self.dims = dims
        self.foot = FootGeometry(r_mm=dims.foot_r_mm, axis_mm=dims.foot_axis_mm)
        self.hemiparetic = config.gait == "hemiparetic"
        self.passes: list[PassPlan] = []
        self.stands: list[_Stand] = []
        self._plan()
        self.duration_s = self.stands[-1].t1

    # ----- planning -------------------------------------------------------------------
    def _side_params(self, side: str) -> dict[str, float]:
        g: GaitConfig = self.config.walking
        stride_s = 120.0 / g.cadence_steps_min
        step_mm = g.speed_m_s * 1000.0 * 60.0 / g.cadence_steps_min
        if not self.hemiparetic:
            stance = {s: g.stance_fraction for s in SIDES}
            lengths = {s: step_mm for s in SIDES}
            knee = {s: g.swing_knee_flexion_deg for s in SIDES}
            to_p = {s: g.toe_off_pitch_deg for s in SIDES}
            hs_p = {s: g.heel_strike_pitch_deg for s in SIDES}
            circ = {s: 0.0 for s in SIDES}
        else:
            p = g.paretic_side
            n = "L" if p == "R" else "R"
            r = g.paretic_step_ratio
            stance = {p: g.paretic_stance_fraction, n: g.nonparetic_stance_fraction}
            lengths = {p: step_mm * 2 * r / (1 + r), n: step_mm * 2 / (1 + r)}
            knee = {p: g.paretic_knee_flexion_deg, n: g.swing_knee_flexion_deg}
            to_p = {p: g.paretic_toe_off_pitch_deg, n: g.toe_off_pitch_deg}
            hs_p = {p: g.paretic_heel_strike_pitch_deg, n: g.heel_strike_pitch_deg}
            circ = {p: g.circumduction_mm, n: 0.0}
        double_support = (stance["R"] + stance["L"] - 1) * stride_s / 2
        swing = (1 - stance[side]) * stride_s
        return {
            "stride_s": stride_s,
            "swing_s": swing,
            "step_s": double_support + swing,
            "length_mm": lengths[side],
            "knee_deg": knee[side],
            "to_pitch": math.radians(to_p[side]),
            "hs_pitch": math.radians(hs_p[side]),
            "circumduction_mm": circ[side],
        }

    def _plan(self) -> None:
        c = self.config
        ax = self.dims.ankle_along_mm
        half_line = c.scene.line_length_mm / 2
        direction = c.first_direction
        heading = 0.0 if direction == 1 else math.pi
        pelvis_x = 0.0
        t = c.static_s
        self.stands.append(_Stand(0.0, t, pelvis_x, heading, 0.0))
        for k in range(c.n_passes):
            goal = direction * half_line
            distance = abs(goal - pelvis_x)
            origin = pelvis_x - direction * ax
            plan = self._plan_pass(direction, origin, t, distance)
            self.passes.append(plan)
            pelvis_x = origin + direction * (plan.steps[-1].a_mm + ax)
            t = plan.t_end
            last = k == c.n_passes - 1
            t_next = t + (c.end_stand_s if last else c.turn_s)
            self.stands.append(_Stand(t, t_next, pelvis_x, heading, 0.0 if last else math.pi))
            if not last:
                heading += math.pi
                direction = -direction
            t = t_next

    def _plan_pass(
        self, direction: int, origin: float, t_start: float, distance: float
    ) -> PassPlan:
        params = {s: self._side_params(s) for s in SIDES}
        stride_s = params["R"]["stride_s"]
        rocker_s = _ROCKER_FRACTION * stride_s
        rise_s = _HEEL_RISE_FRACTION * stride_s
        order = ["R", "L"]
        footprint = {"R": 0.0, "L": 0.0}
        steps: list[Step] = []
        t_hs = t_start + rise_s + params["R"]["swing_s"]
        k = 0
        while True:
            side = order[k % 2]
            p = params[side]
            other = order[(k + 1) % 2]
            a_new = footprint[other] + p["length_mm"]
            if a_new > distance and k >= 2:
                break
            if k > 0:
                t_hs = steps[-1].t_hs + p["step_s"]
            steps.append(Step(t_hs, t_hs - p["swing_s"], side, a_new, p["length_mm"], k > 0))
            footprint[side] = a_new
            k += 1
        # Closing step: the trailing foot comes alongside.
        side = order[k % 2]
        other = order[(k + 1) % 2]
        t_hs = steps[-1].t_hs + params[side]["step_s"]
        closing = footprint[other]
        steps.append(
            Step(
                t_hs,
                t_hs - params[side]["swing_s"],
                side,
                closing,
                closing - footprint[side],
                False,
            )
        )
        steps[-2] = replace(steps[-2], steady=False)
        t_end = t_hs + rocker_s + _SETTLE_S

        ax = self.dims.ankle_along_mm
        knots_t = [t_start - 1.0, t_start]
        knots_a = [ax, ax]
        prints = {"R": 0.0, "L": 0.0}
        for st in steps:
            prints[st.side] = st.a_mm
            knots_t.append(st.t_hs)
            knots_a.append((prints["R"] + prints["L"]) / 2 + ax)
        knots_t += [t_end, t_end + 1.0]
        knots_a += [steps[-1].a_mm + ax] * 2
        pelvis_a = PchipInterpolator(np.array(knots_t), np.array(knots_a))

        hs_t = np.array([s.t_hs for s in steps])
        phase = np.pi * np.arange(len(steps)) + (0.0 if steps[0].side == "R" else np.pi)
        step_s = params["R"]["step_s"] + params["L"]["step_s"]
        phase_t = np.concatenate([[hs_t[0] - step_s], hs_t, [hs_t[-1] + step_s]])
        phase_rad = np.concatenate([[phase[0] - 2 * np.pi], phase, [phase[-1] + 2 * np.pi]])
        ramp = (t_start, steps[1].t_hs, steps[-3].t_hs if len(steps) > 3 else steps[-2].t_hs, t_hs)
        plan = PassPlan(
            direction, origin, t_start, t_end, steps, pelvis_a, phase_t, phase_rad, ramp
        )
        plan.feet = {s: self._foot_track(plan, s, params[s], rocker_s, rise_s) for s in SIDES}
        self._fit_swing_lift(plan, params)
        return plan

    def _foot_track(
        self, plan: PassPlan, side: str, p: dict[str, float], rocker_s: float, rise_s: float
    ) -> list[Stance | Swing]:
        lat = self.dims.hip_half_width_mm * (1 if side == "R" else -1)
        out = 1 if side == "R" else -1
        mine = [s for s in plan.steps if s.side == side]
        track: list[Stance | Swing] = []
        a, t_hs, t0 = 0.0, None, -math.inf
        for st in mine:
            t_flat = t0 if t_hs is None else t_hs + rocker_s
            stance = Stance(
                t0,
                st.t_to,
                a,
                lat,
                t_hs,
                t_flat,
                st.t_to - rise_s,
                st.t_to,
                p["hs_pitch"],
                p["to_pitch"],
            )
            track.append(stance)
            track.append(
                Swing(
                    st.t_to,
                    st.t_hs,
                    a + self.foot.axis_mm,
                    st.a_mm,
                    lat,
                    lat,
                    -p["to_pitch"],
                    p["hs_pitch"],
                    stance.pitch_rate_at_toe_off(),
                    -2 * p["hs_pitch"] / rocker_s,
                    0.0,
                    out * p["circumduction_mm"],
                )
            )
            a, t_hs, t0 = st.a_mm, st.t_hs, st.t_hs
        t_flat = t0 if t_hs is None else t_hs + rocker_s
        track.append(Stance(t0, math.inf, a, lat, t_hs, t_flat, math.inf, None, p["hs_pitch"], 0.0))
        return track

    def _fit_swing_lift(self, plan: PassPlan, params: dict[str, dict[str, float]]) -> None:
        """Choose each swing's clearance so the peak knee flexion meets the target."""
        d = self.dims
        for side in SIDES:
            target = math.radians(params[side]["knee_deg"])
            track = plan.feet[side]
            for i, seg in enumerate(track):
                if not isinstance(seg, Swing):
                    continue
                ts = np.linspace(seg.t0, seg.t1, 41)
                hip = self._pass_hips(plan, ts)[side]

                def peak(
                    lift: float, seg: Swing = seg, ts: NDArray = ts, hip: NDArray = hip
                ) -> float:
                    ha, hh, pitch, lat = seg.state(ts, self.foot, lift)
                    ankle = plan.to_world(*self._ankle_from_heel(ha, hh, pitch), lat)
                    dist = np.linalg.norm(ankle - hip, axis=-1)
                    return float(np.max(_knee_flexion(dist, d.thigh_mm, d.shank_mm)))

                lo, hi = 0.0, 600.0
                if peak(_MIN_LIFT_MM) >= target:
                    lift = _MIN_LIFT_MM
                else:
                    for _ in range(40):
                        mid = (lo + hi) / 2
                        lo, hi = (mid, hi) if peak(mid) < target else (lo, mid)
                    lift = (lo + hi) / 2
                track[i] = replace(seg, lift_mm=lift)

    # ----- evaluation -----------------------------------------------------------------
    def _ankle_from_heel(
        self, heel_a: NDArray[np.float64], heel_h: NDArray[np.float64], pitch: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        d = self.dims
        c, s = np.cos(pitch), np.sin(pitch)
        return (
            heel_a + d.ankle_along_mm * c - d.ankle_above_mm * s,
            heel_h + d.ankle_along_mm * s + d.ankle_above_mm * c,
        )

    def _foot_local(
        self, plan: PassPlan, side: str, t: NDArray[np.float64], ground: bool
    ) -> tuple[NDArray[np.float64], ...]:
        """Heel centre (a, h), pitch and lateral position of one foot in a pass."""
        a = np.zeros_like(t)
        h = np.zeros_like(t)
        pitch = np.zeros_like(t)
        lat = np.zeros_like(t)
        for seg in plan.feet[side]:
            m = (t >= seg.t0) & (t < seg.t1)
            if not m.any():
                continue
            if isinstance(seg, Swing):
                a[m], h[m], pitch[m], lat[m] = seg.state(t[m], self.foot, 0.0 if ground else None)
            else:
                a[m], h[m], pitch[m] = seg.state(t[m], self.foot)
                lat[m] = seg.l_mm
        return a, h, pitch, lat

    def _pass_pelvis(self, plan: PassPlan, t: NDArray[np.float64]) -> tuple[NDArray, ...]:
        """Pelvis centre (a, h, l) in pass coordinates, and walking weight and phase."""
        g = self.config.walking
        d = self.dims
        w = plan.weight(t)
        phi = plan.phase(t)
        a = plan.pelvis_a(t)
        lat = w * g.pelvis_sway_mm * np.sin(phi)
        h_stand = d.ankle_height_mm + d.leg_mm
        h_des = h_stand - w * (g.pelvis_drop_mm + g.pelvis_bounce_mm * np.cos(2 * phi))
        h_max = np.full_like(t, np.inf)
        for side in SIDES:
            fa, fh, fp, fl = self._foot_local(plan, side, t, ground=True)
            ankle_a, ankle_h = self._ankle_from_heel(fa, fh, fp)
            hip_l = lat + (d.hip_half_width_mm if side == "R" else -d.hip_half_width_mm)
            reach2 = d.leg_mm**2 - (ankle_a - a) ** 2 - (fl - hip_l) ** 2
            if np.any(reach2 <= 0):
                raise GaitPlanError(
                    "walking.speed_m_s / cadence_steps_min give steps too long for the "
                    f"subject's legs ({d.leg_mm:.0f} mm)"
                )
            h_max = np.minimum(h_max, ankle_h + np.sqrt(reach2))
        limit = h_max - 1.0 * w
        k = np.maximum(_SOFTMIN_MM * w, 1e-9)
        lo = np.minimum(h_des, limit)
        h = lo - k * np.log1p(np.exp(-np.abs(h_des - limit) / k))
        return a, h, lat, w, phi

    def _pass_hips(self, plan: PassPlan, t: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        a, h, lat, _, _ = self._pass_pelvis(plan, t)
        hw = self.dims.hip_half_width_mm
        return {"R": plan.to_world(a, h, lat + hw), "L": plan.to_world(a, h, lat - hw)}

    def skeleton(self, t_s: NDArray[np.float64]) -> Skeleton:
        """Joint positions at times ``t_s`` (shape (T,)), world frame, mm."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        n = t.shape[0]
        d = self.dims
        g = self.config.walking
        psi = np.zeros(n)
        pelvis = np.zeros((n, 3))
        w = np.zeros(n)
        phi = np.zeros(n)
        heel = {s: np.zeros((n, 3)) for s in SIDES}
        pitch = {s: np.zeros(n) for s in SIDES}
        for st in self.stands:
            m = (t >= st.t0) & (t < st.t1) if st is not self.stands[-1] else t >= st.t0
            if not m.any():
                continue
            frac = smoothstep((t[m] - st.t0) / max(st.t1 - st.t0, 1e-9))
            psi[m] = st.heading0_rad + st.turn_rad * frac
            fwd, right = heading_vectors(psi[m])
            pelvis[m] = np.array([st.pelvis_x_mm, 0.0, 0.0]) + UP * (d.ankle_height_mm + d.leg_mm)
            for s in SIDES:
                lat = d.hip_half_width_mm * (1 if s == "R" else -1)
                base = np.array([st.pelvis_x_mm, d.foot_r_mm, 0.0])
                heel[s][m] = base - fwd * d.ankle_along_mm + right * lat
        for plan in self.passes:
            m = (t >= plan.t_start) & (t < plan.t_end)
            if not m.any():
                continue
            tm = t[m]
            psi[m] = 0.0 if plan.direction == 1 else math.pi
            psi[m] = self._heading_of(plan)
            a, h, lat, w[m], phi[m] = self._pass_pelvis(plan, tm)
            pelvis[m] = plan.to_world(a, h, lat)
            for s in SIDES:
                fa, fh, fp, fl = self._foot_local(plan, s, tm, ground=False)
                heel[s][m] = plan.to_world(fa, fh, fl)
                pitch[s][m] = fp
        fwd, right = heading_vectors(psi)
        if self.hemiparetic:
            arm_amp = {g.paretic_side: 0.3 * g.arm_swing_deg}
            arm_amp["L" if g.paretic_side == "R" else "R"] = g.arm_swing_deg
            elbow_extra = {g.paretic_side: 30.0, "L" if g.paretic_side == "R" else "R": 0.0}
        else:
            arm_amp = {s: g.arm_swing_deg for s in SIDES}
            elbow_extra = {s: 0.0 for s in SIDES}

        lean = np.radians(g.trunk_lean_deg) * w
        trunk_axis = np.cos(lean)[:, None] * UP + np.sin(lean)[:, None] * fwd
        trunk_fwd = np.cos(lean)[:, None] * fwd - np.sin(lean)[:, None] * UP
        neck = pelvis + trunk_axis * d.trunk_mm
        head = neck + trunk_axis * (0.105 * self.config.subject.height_mm)
        joints: dict[str, dict[str, NDArray[np.float64]]] = {
            k: {}
            for k in (
                "hip",
                "knee",
                "ankle",
                "heel",
                "toe",
                "toe5",
                "foot_axis",
                "shoulder",
                "elbow",
                "wrist",
                "fingertip",
            )
        }
        for s in SIDES:
            sign = 1.0 if s == "R" else -1.0
            lat_v = right * sign
            hip = pelvis + lat_v * d.hip_half_width_mm
            axis = np.cos(pitch[s])[:, None] * fwd + np.sin(pitch[s])[:, None] * UP
            normal = -np.sin(pitch[s])[:, None] * fwd + np.cos(pitch[s])[:, None] * UP
            hc = heel[s]
            ankle = hc + axis * d.ankle_along_mm + normal * d.ankle_above_mm
            joints["hip"][s] = hip
            joints["ankle"][s] = ankle
            joints["knee"][s] = _two_link_knee(hip, ankle, fwd, d.thigh_mm, d.shank_mm)
            joints["heel"][s] = hc
            joints["toe"][s] = hc + axis * d.foot_axis_mm
            joints["toe5"][s] = hc + axis * d.toe5_along_mm
            joints["foot_axis"][s] = axis
            shoulder = neck + lat_v * d.shoulder_half_width_mm
            alpha = np.radians(arm_amp[s]) * w * (-sign * np.cos(phi))
            elbow_flex = np.radians(10.0 + elbow_extra[s] * w + 8.0 * w) + 0.4 * np.maximum(
                alpha, 0
            )
            abd = math.radians(3.0)
            down = -trunk_axis * math.cos(abd) + lat_v * math.sin(abd)
            upper = np.cos(alpha)[:, None] * down + np.sin(alpha)[:, None] * trunk_fwd
            beta = alpha + elbow_flex
            lower = np.cos(beta)[:, None] * down + np.sin(beta)[:, None] * trunk_fwd
            elbow = shoulder + upper * d.upper_arm_mm
            wrist = elbow + lower * d.forearm_mm
            joints["shoulder"][s] = shoulder
            joints["elbow"][s] = elbow
            joints["wrist"][s] = wrist
            joints["fingertip"][s] = wrist + lower * (0.8 * d.hand_mm)
        return Skeleton(
            fwd=fwd,
            right=right,
            pelvis=pelvis,
            trunk_axis=trunk_axis,
            neck=neck,
            head=head,
            **joints,
        )

    def _heading_of(self, plan: PassPlan) -> float:
        i = self.passes.index(plan)
        return self.stands[i].heading0_rad + self.stands[i].turn_rad

    def walking_weight(self, t_s: NDArray[np.float64]) -> NDArray[np.float64]:
        t = np.asarray(t_s, dtype=np.float64)
        w = np.zeros_like(t)
        for plan in self.passes:
            m = (t >= plan.t_start) & (t < plan.t_end)
            w[m] = plan.weight(t[m])
        return w


def _knee_flexion(dist: NDArray[np.float64], thigh: float, shank: float) -> NDArray[np.float64]:
    cos_inner = (thigh**2 + shank**2 - dist**2) / (2 * thigh * shank)
    return np.pi - np.arccos(np.clip(cos_inner, -1.0, 1.0))


def _two_link_knee(
    hip: NDArray[np.float64],
    ankle: NDArray[np.float64],
    fwd: NDArray[np.float64],
    thigh: float,
    shank: float,
) -> NDArray[np.float64]:
    """Knee position of a two-link leg, bending forward; the leg is never over-extended
    (a hip-ankle distance beyond the leg length would be clipped, and the pelvis height
    limit keeps it within)."""
    v = ankle - hip
    dist = np.linalg.norm(v, axis=-1, keepdims=True)
    u = v / dist
    dist = np.minimum(dist, thigh + shank)
    along = (thigh**2 - shank**2 + dist**2) / (2 * dist)
    height = np.sqrt(np.maximum(thigh**2 - along**2, 0.0))
    w = fwd - np.sum(fwd * u, axis=-1, keepdims=True) * u
    w = w / np.linalg.norm(w, axis=-1, keepdims=True)
    return hip + u * along + w * height
