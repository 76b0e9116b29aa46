"""Results API: report, trends, curves, trajectories, exports (CSV, JSON, TRC, C3D), FHIR."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest
from recordings_util import upload, write_recording

from telegait.server.jobs.worker import run_job


@pytest.fixture
def analysed(live_client, live_clinic, live_ctx, tmp_path):
    pid = live_clinic.patient()
    token = live_clinic.pair(pid)
    ids = []
    for i, n in enumerate((25, 31)):
        done = upload(live_client, token, write_recording(tmp_path / f"s{i}.tgr", n_frames=n))
        assert run_job(live_ctx, done["job_id"]) == "succeeded"
    listed = live_client.get(f"/api/v1/patients/{pid}/analyses",
                             headers=live_clinic.clinician).json()  # fmt: skip
    ids = [a["id"] for a in listed]
    return pid, ids


def test_trends_of_a_key_number_and_of_a_report_path(live_client, live_clinic, analysed):
    pid, ids = analysed
    h = live_clinic.clinician
    reports = {i: live_client.get(f"/api/v1/analyses/{i}", headers=h).json() for i in ids}
    speed = live_client.get(f"/api/v1/patients/{pid}/trends", headers=h,
                            params={"parameter": "walking_speed_m_s"}).json()["points"]  # fmt: skip
    assert {p["analysis_id"]: p["value"] for p in speed} == {
        i: r["report"]["walking_speed_m_s"]["mean"] for i, r in reports.items()}  # fmt: skip
    path = "sides.R.statistics.stride_time_s.mean"
    stride = live_client.get(f"/api/v1/patients/{pid}/trends", headers=h,
                             params={"parameter": path}).json()["points"]  # fmt: skip
    from pipeline_stub import stride_time_s_for

    assert sorted(round(p["value"], 2) for p in stride) == sorted(
        [round(stride_time_s_for(25), 2), round(stride_time_s_for(31), 2)])  # fmt: skip
    bad = live_client.get(f"/api/v1/patients/{pid}/trends", headers=h,
                          params={"parameter": "a;drop"})  # fmt: skip
    assert bad.status_code == 400


def test_curves_and_trajectories(live_client, live_clinic, analysed):
    _, ids = analysed
    h = live_clinic.clinician
    curves = live_client.get(f"/api/v1/analyses/{ids[0]}/curves", headers=h).json()
    knee = next(c for c in curves["curves"] if c["side"] == "R" and c["angle"] == "knee_flexion")
    assert len(knee["mean_deg"]) == len(curves["cycle_pct"]) == 51
    tr = live_client.get(f"/api/v1/analyses/{ids[0]}/trajectories", headers=h,
                         params={"step": 2}).json()  # fmt: skip
    assert "R_HEEL" in tr["marker_names"]
    assert np.array(tr["xyz_mm"], dtype=float).shape == (len(tr["t_s"]), len(tr["marker_names"]), 3)


def test_csv_json_trc_and_c3d_exports(live_client, live_clinic, analysed, tmp_path):
    import ezc3d

    _, ids = analysed
    h = live_clinic.clinician
    report = live_client.get(f"/api/v1/analyses/{ids[0]}", headers=h).json()["report"]
    rows = list(csv.DictReader(io.StringIO(
        live_client.get(f"/api/v1/analyses/{ids[0]}/export/csv", headers=h).text)))  # fmt: skip
    assert len(rows) == len(report["strides"])
    assert float(rows[0]["heel_strike_s"]) == pytest.approx(report["strides"][0]["heel_strike_s"])
    assert live_client.get(f"/api/v1/analyses/{ids[0]}/export/json", headers=h).json() == report
    trc = live_client.get(f"/api/v1/analyses/{ids[0]}/export/trc", headers=h).text.splitlines()
    tr = live_client.get(f"/api/v1/analyses/{ids[0]}/trajectories", headers=h).json()
    assert trc[0].startswith("PathFileType\t4") and len(trc) == 6 + len(tr["t_s"])
    body = live_client.get(f"/api/v1/analyses/{ids[0]}/export/c3d", headers=h).content
    path = tmp_path / "a.c3d"
    path.write_bytes(body)
    c = ezc3d.c3d(str(path))
    assert c["parameters"]["POINT"]["LABELS"]["value"] == tr["marker_names"]
    points = c["data"]["points"]
    heel = tr["marker_names"].index("R_HEEL")
    assert points[:3, heel, 0] == pytest.approx(tr["xyz_mm"][0][heel], abs=0.01)
    contexts = c["parameters"]["EVENT"]["LABELS"]["value"]
    n_events = sum(len(s["heel_strike_s"]) + len(s["toe_off_s"]) for s in report["sides"].values())
    assert len(contexts) == n_events


def test_fhir_bundle_has_one_observation_per_gait_parameter(live_client, live_clinic, analysed):
    pid, ids = analysed
    h = live_clinic.clinician
    a = live_client.get(f"/api/v1/analyses/{ids[0]}", headers=h).json()
    bundle = live_client.get(f"/api/v1/analyses/{ids[0]}/fhir", headers=h).json()
    assert bundle["resourceType"] == "Bundle" and bundle["type"] == "collection"
    obs = {e["resource"]["code"]["coding"][0]["code"]: e["resource"] for e in bundle["entry"]}
    assert obs["walking-speed"]["valueQuantity"]["value"] == round(a["walking_speed_m_s"], 4)
    assert obs["cadence"]["valueQuantity"]["code"] == "/min"
    assert all(o["subject"]["reference"] == f"Patient/{pid}" for o in obs.values())
    assert set(obs) <= {"walking-speed", "step-length", "cadence", "double-support",
                        "step-length-asymmetry"}  # fmt: skip


def test_the_agent_reads_only_its_own_patients_progress(live_client, live_clinic, live_ctx,
                                                        analysed, tmp_path):  # fmt: skip
    pid, ids = analysed
    other = live_clinic.patient(ref="p-2", name="Bo Other")
    other_token = live_clinic.pair(other)
    mine_token = live_clinic.pair(pid, name="hall")
    h = live_clinic.clinician
    reports = [live_client.get(f"/api/v1/analyses/{i}", headers=h).json() for i in ids]
    r = live_client.get("/api/v1/ingest/progress",
                        headers={"Authorization": f"Bearer {mine_token}"})  # fmt: skip
    assert r.status_code == 200, r.text
    items = r.json()["items"]
    newest_first = sorted(reports, key=lambda a: a["recorded_at"], reverse=True)
    assert [i["walking_speed_m_s"] for i in items] == [a["walking_speed_m_s"] for a in newest_first]
    assert [i["step_length_m"] for i in items] == pytest.approx(
        [a["step_length_mm"] / 1000 for a in newest_first])  # fmt: skip
    assert all(i["walking_speed_m_s"] > 0.3 for i in items)
    empty = live_client.get("/api/v1/ingest/progress",
                            headers={"Authorization": f"Bearer {other_token}"})  # fmt: skip
    assert empty.status_code == 200 and empty.json() == {"items": []}
    clinician = live_client.get("/api/v1/ingest/progress", headers=h)
    assert clinician.status_code == 401
    one = live_client.get("/api/v1/ingest/progress", params={"limit": 1},
                          headers={"Authorization": f"Bearer {mine_token}"})  # fmt: skip
    assert len(one.json()["items"]) == 1
