"""The camera view's detected markers: every blob the real pipeline's motion capture found in
each frame of a simulated session, stored with the analysis and served with the labelled
markers."""

from __future__ import annotations

import uuid
from collections.abc import Iterator

import numpy as np
import pytest
from recordings_util import upload
from sqlalchemy import func, select

from telegait.gait.calibration import SceneCalibration
from telegait.gait.pipeline import analyse_session
from telegait.recording import open_recording
from telegait.server.analyses import service as analyses_service
from telegait.server.analyses.models import Analysis
from telegait.server.analyses.pipeline import Pipeline, load_pipeline
from telegait.server.audit.models import AuditEvent
from telegait.server.core import migrate
from telegait.server.core.context import ServerContext
from telegait.server.core.db import session_scope
from telegait.server.jobs.worker import run_job
from telegait.server.recordings.models import Recording, Scene
from tests.server.conftest import server_settings

REAL_PIPELINE = "telegait.server.analyses.gait_pipeline:analyse_recording"


@pytest.fixture
def live_ctx(tmp_path) -> Iterator[ServerContext]:
    """The live context of conftest with the server's own pipeline instead of the stub."""
    url = f"sqlite:///{tmp_path / 'live.db'}"
    migrate.upgrade(url)
    context = ServerContext.from_settings(
        server_settings(tmp_path, database_url=url, pipeline=REAL_PIPELINE)
    )
    yield context
    context.close()


@pytest.fixture
def analysed(live_client, live_clinic, live_ctx, simulated_home):
    """The simulated home's calibration and session uploaded and analysed by the workers'
    job: (analysis id, session path, scene JSON)."""
    cal_path, session_path = simulated_home
    pid = live_clinic.patient()
    token = live_clinic.pair(pid)
    for path, kind in ((cal_path, "calibration"), (session_path, "session")):
        done = upload(live_client, token, path, kind=kind)
        assert run_job(live_ctx, done["job_id"]) == "succeeded"
    with session_scope(live_ctx.sessionmaker) as s:
        analysis = s.scalars(select(Analysis).where(Analysis.patient_id == uuid.UUID(pid))).one()
        scene = s.scalars(select(Scene).where(Scene.patient_id == uuid.UUID(pid))).one()
        return str(analysis.id), session_path, scene.calibration


def _markers(client, clinic, aid: str, **headers):
    return client.get(f"/api/v1/analyses/{aid}/frames/markers",
                      headers=clinic.clinician | headers)  # fmt: skip


def test_every_frames_detections_are_stored_and_served_as_the_pipeline_found_them(
    live_client, live_clinic, live_ctx, analysed
):
    aid, path, scene = analysed
    with open_recording(path) as rec:  # the pipeline run again, outside the service
        found = analyse_session(rec, SceneCalibration.from_dict(scene)).markers
        n_frames, static_end = rec.n_frames, rec.header.phases[0].end_frame
    assert [m.index for m in found] == list(range(n_frames))

    with session_scope(live_ctx.sessionmaker) as s:
        stored = analyses_service.load_detections(live_ctx, s.get(Analysis, uuid.UUID(aid)))
    assert stored is not None and stored.n_frames == n_frames
    for m in found:
        assert np.array_equal(stored.frame(m.index), m.uv_px.astype(np.float32))

    r = _markers(live_client, live_clinic, aid)
    assert r.status_code == 200, r.text
    body = r.json()
    detected = body["detected_uv_px"]
    assert len(detected) == body["n_frames"] == n_frames
    assert [len(d) for d in detected] == [len(m.uv_px) for m in found]
    for m, uv in zip(found, detected, strict=True):
        assert np.abs(np.reshape(uv, (-1, 2)) - m.uv_px).max(initial=0) <= 0.005 + 1e-4  # rounded
    assert sum(len(d) for d in detected[: static_end + 1]) > 0  # the static trial's are kept
    # The labelled markers are among the detections (the scene's interferers and hot pixels
    # are not detected at all).
    labelled = [sum(p is not None for p in uv_k) for uv_k in body["uv_px"]]
    walk = [len(detected[j]) for j in body["frames"]]
    assert all(d >= n for d, n in zip(walk, labelled, strict=True)), (walk, labelled)


def test_the_markers_answer_has_an_etag_of_the_stored_data_and_a_reprocess_changes_it(
    live_client, live_clinic, live_ctx, analysed
):
    aid = analysed[0]
    first = _markers(live_client, live_clinic, aid)
    etag = first.headers["etag"]
    assert etag.startswith('"') and first.headers["cache-control"] == "private, no-cache"
    with session_scope(live_ctx.sessionmaker) as s:
        before = s.scalar(
            select(func.count()).where(AuditEvent.action == "analysis.frames_markers")
        )
    again = _markers(live_client, live_clinic, aid, **{"If-None-Match": etag})
    assert again.status_code == 304 and again.content == b""
    with session_scope(live_ctx.sessionmaker) as s:
        after = s.scalar(select(func.count()).where(AuditEvent.action == "analysis.frames_markers"))
    assert after == before + 1  # a 304 is a read too

    # A forced re-analysis by a pipeline that gives no detections (a 3-tuple) replaces them.
    real = load_pipeline(REAL_PIPELINE)
    without = Pipeline(lambda *args: real.analyse(*args)[:3], real.calibrate, real.version)
    with session_scope(live_ctx.sessionmaker) as s:
        a = s.get(Analysis, uuid.UUID(aid))
        recording = s.get(Recording, a.recording_id)
        scene = s.scalars(select(Scene).where(Scene.patient_id == a.patient_id)).one()
        analyses_service.analyse(live_ctx, session=s, recording=recording, path=analysed[1],
                                 pipeline=without, scene=scene, force=True)  # fmt: skip
    redone = _markers(live_client, live_clinic, aid, **{"If-None-Match": etag})
    assert redone.status_code == 200 and redone.headers["etag"] != etag
    assert redone.json()["detected_uv_px"] is None
    assert redone.json()["uv_px"] == first.json()["uv_px"]


def test_detected_markers_need_a_login_and_are_hidden_from_other_clinics(
    live_client, live_clinic, other_clinic_live, analysed
):
    aid = analysed[0]
    url = f"/api/v1/analyses/{aid}/frames/markers"
    assert live_client.get(url).status_code == 401
    stranger = live_client.get(url, headers=other_clinic_live.clinician)
    assert stranger.status_code == 404 and "detected_uv_px" not in stranger.text
    unknown = live_client.get(f"/api/v1/analyses/{uuid.uuid4()}/frames/markers",
                              headers=other_clinic_live.clinician)  # fmt: skip
    assert stranger.json() == unknown.json()  # the same answer as an id that does not exist
    assert _markers(live_client, live_clinic, aid).json()["detected_uv_px"]
