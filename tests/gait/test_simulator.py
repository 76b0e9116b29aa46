"""The simulator's truth marker trajectories through the gait pipeline (skipped until it exists)."""

import numpy as np
import pytest

simulate = pytest.importorskip("telegait.simulate")
if not hasattr(simulate, "simulate_session"):
    pytest.skip("telegait.simulate.simulate_session not available yet", allow_module_level=True)

from telegait.gait.analyse import analyse_trajectories  # noqa: E402
from telegait.gait.trajectories import MarkerTrajectories  # noqa: E402


@pytest.mark.xfail(
    strict=True,
    reason="known shortfall (docs/gait.md): on the simulator's foot the toe marker rises while "
    "the foot rolls about the toe tip, so toe off from the toe plateau is 150-320 ms early and "
    "no stride passes the event-order check; marker_visible is also under review",
)
def test_truth_trajectories_give_the_truth_events_and_step_lengths():
    sim = simulate.simulate_session(simulate.SessionConfig(seed=1, gait="normal"))
    tr = sim.truth
    rng = np.random.default_rng(1)
    xyz = np.asarray(tr.marker_xyz_mm, dtype=np.float64)
    xyz = xyz + rng.normal(0.0, 2.0, xyz.shape)
    traj = MarkerTrajectories(
        np.asarray(tr.timestamps_us) * 1e-6,
        tuple(tr.marker_names),
        xyz,
        np.asarray(tr.floor_normal),
        float(tr.floor_offset_mm),
    )
    rep = analyse_trajectories(traj)
    assert rep.status != "failed", rep.reasons
    errors = []
    for s in "RL":
        truth = np.asarray(tr.heel_strike_s[s])
        for st in (x for x in rep.strides if x.side == s and x.accepted):
            errors.append(1000 * np.min(np.abs(truth - st.heel_strike_s)))
    assert errors and np.median(errors) <= 15.0
    assert abs(rep.cadence_steps_min.mean / tr.cadence_steps_min - 1) < 0.02
