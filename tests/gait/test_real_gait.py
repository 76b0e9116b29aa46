"""Two lab trials (Vicon 100 Hz), degraded to a Kinect-like 30 fps with jitter and noise."""

from pathlib import Path

import numpy as np
import pytest

from telegait.gait.analyse import prepare_trajectories
from telegait.gait.events import detect_events
from telegait.gait.spatiotemporal import stable_position_mm
from telegait.gait.trajectories import MarkerTrajectories
from telegait.params import EventParams, GaitParams

DATA = Path("/work/shared/data/real-gait")
FEET = {"R_HEEL": "RHEE", "R_TOE": "RTOE", "L_HEEL": "LHEE", "L_TOE": "LTOE"}


def _kinect_like(name, rng):
    d = np.load(DATA / f"{name}.npz")
    names = list(d["marker_names"])
    t = d["time_s"]
    t30 = np.arange(t[0] + rng.uniform(0, 1 / 30), t[-1], 1 / 30)
    t30 = np.sort(np.clip(t30 + rng.normal(0, 0.002, t30.size), t[0], t[-1]))
    cols = [names.index(v) for v in FEET.values()]
    x = np.stack(
        [np.stack([np.interp(t30, t, d["markers"][:, c, k]) for k in range(3)], -1) for c in cols],
        1,
    )
    x += rng.normal(0.0, 2.0, x.shape)
    tr = MarkerTrajectories(t30, tuple(FEET), x, np.array([0.0, 0.0, 1.0]), 0.0)
    walk = np.zeros(3)
    walk[int(d["walk_axis"])] = float(d["walk_sign"])
    return tr, d, walk


@pytest.mark.skipif(not DATA.exists(), reason="real-gait data not available")
@pytest.mark.parametrize("name", ["ktk_walk_cgm21", "omcs_overground_pig_child"])
def test_heel_strikes_and_step_lengths_agree_with_the_lab(name):
    rng = np.random.default_rng(7)
    hs_err, step_err = [], []
    for _ in range(3):
        tr, d, walk = _kinect_like(name, rng)
        pr, _ = prepare_trajectories(tr, GaitParams())
        psi = {}
        for s, side in (("R", "Right"), ("L", "Left")):
            ev = detect_events(
                pr.t_s,
                pr.height_mm(f"{s}_HEEL"),
                pr.height_mm(f"{s}_TOE"),
                EventParams(left_clip_rate=0.33, right_clip_rate=0.33),
                method="alg6_contact",
                contact_band_mm=30.0,
            )
            ref = d[f"ev_{side}_Foot_Strike"]
            for r in ref:
                hs_err.append(1000 * np.min(np.abs(ev.heel_strike_s - r)))
            heel = pr.marker(f"{s}_HEEL")
            psi[s] = [
                (hs, stable_position_mm(pr.t_s, heel, a, b, walk))
                for hs, (a, b) in zip(ev.heel_strike_s, ev.heel_plateaus, strict=True)
            ]
        for t_ref, side, length in zip(
            d["ref_step_time_s"], d["ref_step_side"], d["ref_step_length_mm"], strict=True
        ):
            other = "L" if side == "R" else "R"
            mine = min(psi[side], key=lambda p: abs(p[0] - t_ref))
            prev = [p for p in psi[other] if p[0] < mine[0]]
            if abs(mine[0] - t_ref) < 0.1 and prev:
                step_err.append(mine[1] - prev[-1][1] - length)
    assert len(step_err) >= 6
    assert np.median(hs_err) <= 60.0
    assert np.median(np.abs(step_err)) <= 25.0
