import json
from itertools import pairwise

import numpy as np
import pytest
from walker import STANCE, synthetic_walk

from telegait.gait.analyse import (
    analyse_trajectories,
    angle_cycles,
    initiation_termination,
    prepare_trajectories,
)
from telegait.gait.kinematics import sagittal_angles_deg
from telegait.gait.passes import Walkway
from telegait.gait.profile import normative_mean_deg
from telegait.gait.report import PIPELINE_VERSION, GaitReport
from telegait.gait.spatiotemporal import Contact, build_strides
from telegait.gait.trajectories import MarkerTrajectories
from telegait.params import GaitParams, PipelineParams


def _report(seed=0, **kw):
    tr, truth = synthetic_walk(np.random.default_rng(seed), noise_mm=2.0, jitter_s=0.003, **kw)
    return analyse_trajectories(tr, subject="walker"), tr, truth


def test_walker_session_gives_true_spatiotemporal_values_and_angles():
    rep, tr, truth = _report(duration_s=10.0)
    assert rep.status == "ok", rep.reasons
    pp = PipelineParams()
    contact = analyse_trajectories(
        tr,
        params=pp.model_copy(
            update={"gait": pp.gait.model_copy(update={"event_method": "alg6_contact"})}
        ),
    )
    assert rep.pipeline_version == PIPELINE_VERSION and rep.params == PipelineParams()
    assert len(rep.passes) == 1
    assert abs(np.dot(rep.passes[0].direction, truth.e_fwd)) > 0.999
    for s in "RL":
        side = rep.sides[s]
        st = side.statistics
        assert side.n_strides_used >= 4
        assert abs(st["step_length_mm"].mean / truth.step_length_mm - 1) < 0.01
        assert abs(st["stride_length_mm"].mean / truth.stride_length_mm - 1) < 0.01
        # below the bench goal of 1 % (docs/gait.md, "Known shortfalls"); the walker's
        # markers are its rocker points, so the marker-curve method is checked here and the
        # rigid-foot default on the simulator (test_simulator.py)
        st_c = contact.sides[s].statistics
        assert abs(st_c["stance_s"].mean / (STANCE * 1.1) - 1) < 0.06
        assert abs(st_c["swing_s"].mean / ((1 - STANCE) * 1.1) - 1) < 0.06
        assert abs(st["stride_time_s"].mean - 1.1) < 0.011  # 1 %
        curve = np.array(side.curves["knee_flexion"].mean_deg)
        assert curve.shape == (51,)
        assert side.gps_deg is not None and side.gps_deg > 0
        phases = rep.strides[1].phases_start_pct
        assert list(phases) == ["LR", "MSt", "TSt", "PSw", "ISw", "MSw", "TSw"]
        assert all(a < b for a, b in pairwise(phases.values()))
    assert abs(rep.cadence_steps_min.mean - 120 / 1.1) < 1.0
    assert abs(rep.walking_speed_m_s.mean - 1300 / 1100) < 0.015
    assert rep.symmetry_index_pct["step_length_mm"] < 1.0


def test_cadence_of_an_asymmetric_gait_is_two_steps_per_stride():
    """Left steps of 0.462 s, right steps of 0.638 s, strides of 1.1 s: 109.1 steps/min (the
    mean of 60 / step time would say 112.0)."""
    tr, _ = synthetic_walk(np.random.default_rng(3), duration_s=10.0, left_phase=0.42)
    rep = analyse_trajectories(tr, subject="asymmetric")
    steps = {s: [st.values["step_time_s"] for st in rep.strides
                 if st.accepted and st.side == s and st.values.get("step_time_s")]
             for s in "RL"}  # fmt: skip
    assert np.median(steps["L"]) == pytest.approx(0.462, abs=0.01)
    assert np.median(steps["R"]) == pytest.approx(0.638, abs=0.01)
    assert rep.cadence_steps_min.mean == pytest.approx(120 / 1.1, abs=0.5)


def test_angle_curves_match_the_truth_within_3_degrees_rmse():
    rep, _, truth = _report(seed=1)
    for s in "RL":
        for st in [x for x in rep.strides if x.side == s and x.accepted]:
            tq = st.heel_strike_s + np.linspace(0, 1, 51) * (
                st.next_heel_strike_s - st.heel_strike_s
            )
            for a in ("hip_flexion", "knee_flexion", "ankle_dorsiflexion"):
                ref = np.interp(tq, truth.t_s, truth.angles_deg[f"{s}_{a}"])
                assert st.rom_deg[a] is not None
                assert abs(st.rom_deg[a] - (ref.max() - ref.min())) < 3.0


def test_report_round_trips_through_json_and_has_a_schema():
    rep, _, _ = _report()
    again = GaitReport.model_validate_json(rep.model_dump_json())
    assert again == rep
    schema = GaitReport.model_json_schema()
    assert "pipeline_version" in schema["properties"]
    json.dumps(schema)


def test_standing_subject_has_no_walking_pass_and_no_numbers():
    tr, _ = synthetic_walk(np.random.default_rng(0), duration_s=3.0)
    still = np.repeat(tr.xyz_mm[:1], tr.n_frames, axis=0)
    rep = analyse_trajectories(tr.with_xyz(tr.t_s, still, tr.filled))
    assert rep.status == "failed" and "no walking pass" in rep.reasons[0]
    assert rep.sides == {} and rep.strides == []


def test_too_few_strides_is_insufficient_with_the_count():
    rep, _, _ = _report(duration_s=5.0)
    assert rep.status == "insufficient"
    assert any("fewer than 4" in r for r in rep.reasons)
    assert all(rep.sides[s].n_strides_used < 4 for s in "RL")


def test_subject_outside_the_walking_line_is_refused():
    tr, truth = synthetic_walk(np.random.default_rng(0))
    lat = np.cross(tr.floor_normal, truth.e_fwd)
    start = -tr.floor_offset_mm * tr.floor_normal + 2000 * lat
    way = Walkway(start, start + 8000 * truth.e_fwd, half_width_mm=500)
    rep = analyse_trajectories(tr, walkway=way)
    assert rep.status == "failed" and "walking line" in rep.reasons[0]


def test_occluded_strides_are_rejected_with_the_reason():
    tr, _ = synthetic_walk(np.random.default_rng(0), duration_s=10.0)
    xyz = tr.xyz_mm.copy()
    cols = [tr.index(n) for n in ("R_KNEE", "R_ANKLE", "R_HIP")]
    for start in range(60, 150, 7):  # repeated 5-frame occlusions over three R strides
        xyz[start : start + 5, cols] = np.nan
    rep = analyse_trajectories(tr.with_xyz(tr.t_s, xyz, tr.filled))
    rejected = [
        r
        for r in rep.strides
        if r.side == "R" and not r.accepted and any("occlusion" in x for x in r.rejection_reasons)
    ]
    assert rejected
    assert rep.sides["R"].rejection_counts.get("low quality", 0) >= 1
    # The occlusion scale is a parameter: with the score reaching 0 only when every sample is
    # filled, the same strides keep a higher occlusion score.
    lenient = PipelineParams(gait=GaitParams(quality_filled_zero=1.0))
    again = analyse_trajectories(tr.with_xyz(tr.t_s, xyz, tr.filled), params=lenient)
    occluded = [
        (a, b)
        for a, b in zip(rep.strides, again.strides, strict=True)
        if a.quality_components.get("occlusion", 1.0) < 1.0
    ]
    assert len(occluded) >= len(rejected)
    assert all(b.quality_components["occlusion"] > a.quality_components["occlusion"]
               for a, b in occluded)  # fmt: skip


def test_missing_foot_markers_fail_with_the_names():
    tr, _ = synthetic_walk(np.random.default_rng(0), duration_s=3.0)
    keep = [i for i, n in enumerate(tr.marker_names) if n != "L_TOE"]
    small = MarkerTrajectories(
        tr.t_s,
        tuple(tr.marker_names[i] for i in keep),
        tr.xyz_mm[:, keep],
        tr.floor_normal,
        tr.floor_offset_mm,
    )
    rep = analyse_trajectories(small)
    assert rep.status == "failed" and "L_TOE" in rep.reasons[0]


def test_custom_params_are_stored():
    tr, _ = synthetic_walk(np.random.default_rng(0), duration_s=4.0)
    params = PipelineParams(gait=GaitParams(min_strides_per_side=1, event_method="alg6"))
    rep = analyse_trajectories(tr, params=params)
    assert rep.params.gait.min_strides_per_side == 1 and rep.event_method == "alg6"


def test_a_pass_gives_its_middle_strides_on_both_sides_even_with_the_closing_strike_missed():
    # The simulator's pass: R0 (first step from standing) L0 R1 L1 R2 L2 R3 (closing step: R
    # comes alongside, L stays). Steady strides: R1-R2 and L0-L1 (the simulator marks the first,
    # the second last and the closing step unsteady). The closing strike R3 is often missed.
    hs = {"R": [0.7, 1.84, 2.98, 4.12], "L": [1.27, 2.41, 3.55]}
    to = {"R": [0.25, 1.39, 2.53, 3.67], "L": [0.82, 1.96, 3.1]}
    for hs_r in (hs["R"], hs["R"][:-1]):
        got = {}
        for s, strikes, other in (("R", hs_r, hs["L"]), ("L", hs["L"], hs_r)):
            for a, b in pairwise(strikes):
                got[(s, a)] = initiation_termination(a, b, np.array(other), np.array(to[s]))
        steady = [k for k, (first, last) in got.items() if not (first or last)]
        assert steady == [("R", 1.84), ("L", 1.27)]
        assert got[("R", 0.7)] == (True, False)
        assert got[("L", 2.41)] == (False, True)


def test_walker_strides_are_all_accepted_but_the_ends_of_the_pass():
    rep, _, _ = _report(duration_s=10.0)
    for s in "RL":
        mine = [st for st in rep.strides if st.side == s]
        assert all(st.accepted for st in mine[1:-1]), [st.rejection_reasons for st in mine]
        assert not mine[-1].accepted and "last stride of the pass" in mine[-1].rejection_reasons
    # R's first strike (t = 0) is at the edge of the recording, so L's first stride is the
    # pass's initiation; R's first detected stride (from 1.1 s) follows L's strike at 0.55 s.
    first = {s: next(st for st in rep.strides if st.side == s) for s in "RL"}
    assert first["R"].accepted and not first["L"].accepted


def test_stride_toe_off_and_step_come_only_from_plausible_events():
    # R strikes at 1.0 and 2.1 s (stride 1.1 s), L strikes at 0.45 and 1.55 s, true R toe off
    # at 1.66 s. Candidates before L's strike (1.2 s: a swing dip) or in the last tenth of the
    # stride (2.05 s) are not the toe off; a spurious L strike 0.05 s before R's is no step.
    r = [Contact(1.0, 1.4, 0.0), Contact(2.1, 2.5, 1300.0)]
    left = [Contact(0.45, 0.85, -650.0), Contact(1.55, 1.95, 650.0)]
    (st,) = build_strides("R", 0, r, np.array([1.2, 1.66, 2.05]), left, np.array([1.12]))
    assert st.to_s == 1.66
    assert st.values["stance_pct"] == pytest.approx(60.0)
    assert st.values["step_length_mm"] == 650.0 and st.values["step_time_s"] == 0.55
    spurious = [Contact(0.95, 1.3, -20.0), *left[1:]]
    (st,) = build_strides("R", 0, r, np.array([1.66]), spurious, np.array([1.12]))
    assert st.values["step_length_mm"] is None
    assert any("no step length" in why for why in st.reasons)


def test_without_the_other_foot_s_strike_a_mid_stance_toe_off_is_not_the_stride_s():
    # L's strike in R's stride is missed. A spurious R toe off 0.35 of the stride after R's
    # strike (seen on a hemiparetic bench walk) is no toe off: the true one (1.66 s) is taken,
    # and without it the stride has no stance rather than a 0.35 one.
    r = [Contact(1.0, 1.4, 0.0), Contact(2.1, 2.5, 1300.0)]
    left = [Contact(0.45, 0.85, -650.0)]
    (st,) = build_strides("R", 0, r, np.array([1.385, 1.66]), left, np.array([1.12]))
    assert st.to_s == 1.66 and st.opp_hs_s is None
    (st,) = build_strides("R", 0, r, np.array([1.385]), left, np.array([1.12]))
    assert st.to_s is None and st.values["stance_s"] is None
    assert "no toe off of this foot between its heel strikes" in st.reasons
    (st,) = build_strides("R", 0, r, np.array([1.385]), left, np.array([1.12]),
                          params=GaitParams(min_stance_share=0.3))  # fmt: skip
    assert st.to_s == 1.385


def test_report_with_a_hidden_segment_round_trips_through_json():
    # A knee never seen: no thigh or shank length, so marker fit rests on the foot alone; no
    # NaN may reach the report (JSON null, which the model then refuses: the service stores it).
    tr, _ = synthetic_walk(np.random.default_rng(0), noise_mm=2.0, jitter_s=0.003)
    xyz = tr.xyz_mm.copy()
    xyz[:, tr.index("R_KNEE")] = np.nan
    rep = analyse_trajectories(tr.with_xyz(tr.t_s, xyz, tr.filled))
    again = GaitReport.model_validate_json(rep.model_dump_json())
    assert again.strides and all(
        np.isfinite(v) for st in again.strides for v in st.quality_components.values()
    )


def _stride_arrays(rep):
    direction = {p.index: p.direction for p in rep.passes}
    return (
        [st.side for st in rep.strides],
        np.array([(st.heel_strike_s, st.next_heel_strike_s) for st in rep.strides]),
        np.array([direction[st.pass_index] for st in rep.strides]),
        np.array([st.accepted for st in rep.strides]),
    )


def test_rejecting_a_stride_makes_the_curves_the_mean_of_the_remaining_strides():
    rep, tr, _ = _report(duration_s=10.0)
    prepared, _ = prepare_trajectories(tr, rep.params.gait)
    side, hs, e_fwd, accepted = _stride_arrays(rep)
    same = angle_cycles(prepared, side, hs, e_fwd, accepted)
    assert same.gps_deg == rep.gps_deg
    assert [st.rom_deg for st in rep.strides] == same.stride_rom_deg
    for s in "RL":
        assert same.sides[s].curves == rep.sides[s].curves
        assert same.sides[s].rom_deg == rep.sides[s].rom_deg
    k = next(i for i, st in enumerate(rep.strides) if st.side == "R" and st.accepted)
    kept = accepted.copy()
    kept[k] = False
    new = angle_cycles(prepared, side, hs, e_fwd, kept)
    gvs_all = []
    for s in "RL":
        mine = [i for i in range(len(side)) if side[i] == s and kept[i]]
        assert len(mine) >= 3
        gvs = []
        for a in ("hip_flexion", "knee_flexion", "ankle_dorsiflexion"):
            per_stride = []
            for i in mine:  # each stride's curve, normalised here at 0, 2, ..., 100 %
                angle = sagittal_angles_deg(prepared, s, e_fwd[i])[a]
                tq = hs[i, 0] + np.arange(51) / 50 * (hs[i, 1] - hs[i, 0])
                per_stride.append(np.interp(tq, prepared.t_s, angle))
            per_stride = np.array(per_stride)
            curve = new.sides[s].curves[a]
            assert curve.n_strides == len(mine)
            assert np.allclose(curve.mean_deg, per_stride.mean(0), atol=1e-9)
            assert np.allclose(curve.sd_deg, per_stride.std(0, ddof=1), atol=1e-9)
            rom = per_stride.max(1) - per_stride.min(1)
            assert np.allclose(new.sides[s].rom_deg[a].values, rom, atol=1e-9)
            rms = np.sqrt(np.mean((per_stride - normative_mean_deg(a)) ** 2, axis=1))
            gvs.append(rms.mean())
            assert new.sides[s].gvs_deg[a] == pytest.approx(gvs[-1], abs=1e-9)
            changed = np.abs(np.subtract(curve.mean_deg, rep.sides[s].curves[a].mean_deg))
            if s == "R":  # the rejected stride's curve differed from the others (noise)
                assert changed.max() > 1e-3
            else:
                assert changed.max() == 0.0
        assert new.sides[s].gps_deg == pytest.approx(np.sqrt(np.mean(np.square(gvs))), abs=1e-9)
        gvs_all += gvs
    assert new.gps_deg == pytest.approx(np.sqrt(np.mean(np.square(gvs_all))), abs=1e-9)
    assert new.stride_rom_deg == same.stride_rom_deg  # a stride's own ROM stays


def test_angle_cycles_refuses_strides_of_mismatched_shapes():
    rep, tr, _ = _report(duration_s=5.0)
    side, hs, e_fwd, accepted = _stride_arrays(rep)
    with pytest.raises(ValueError, match="e_fwd"):
        angle_cycles(tr, side, hs, e_fwd[:-1], accepted)


def test_a_foot_s_lateral_coordinate_from_the_planes_does_not_move_its_events():
    # Where the feet's lateral coordinate is the plane model's the markers were put on (a swing
    # excursion profile, telegait.gait.foot_planes), not a measurement, the rocker points'
    # kinks are timed in the sagittal plane: a rigid lateral sway of both feet (30 mm, once a
    # stride) leaves the events where they were (toe offs within the search's 1 ms grid).
    # Timed in 3D (a measured lateral coordinate) it moved the heel strikes by 36-53 ms and
    # the toe offs by 3-4 ms.
    tr, truth = synthetic_walk(np.random.default_rng(0), duration_s=10.0)
    lat = np.cross(tr.floor_normal, truth.e_fwd)
    swayed = tr.xyz_mm.copy()
    for k, name in enumerate(tr.marker_names):
        if name[2:] in ("ANKLE", "HEEL", "TOE"):
            phase = 0.0 if name[0] == "R" else np.pi
            swayed[:, k] += 30.0 * np.sin(2 * np.pi * tr.t_s / 1.1 + phase)[:, None] * lat

    def events(xyz, from_planes):
        t = MarkerTrajectories(
            tr.t_s, tr.marker_names, xyz, tr.floor_normal, tr.floor_offset_mm,
            lateral_from_planes=from_planes,
        )  # fmt: skip
        rep = analyse_trajectories(t)
        return {
            (s, key): np.asarray(getattr(rep.sides[s], key))
            for s in "RL"
            for key in ("heel_strike_s", "toe_off_s")
        }

    still, planes, measured = events(tr.xyz_mm, True), events(swayed, True), events(swayed, False)
    for k, ea in still.items():
        assert ea.size >= 7 and planes[k].shape == ea.shape
        assert np.max(np.abs(planes[k] - ea)) <= 0.0015, (k, np.round(planes[k] - ea, 4))
    hs = np.concatenate([measured[s, "heel_strike_s"] - still[s, "heel_strike_s"] for s in "RL"])
    assert np.median(np.abs(hs)) > 0.02  # measured sideways motion is evidence, and kept
