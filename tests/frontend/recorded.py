"""A rendered session for the viewer's camera view: the simulator renders a short home
calibration and one walking pass (IR + depth, Kinect v2 camera), the service's pipeline
calibrates and analyses them as its worker does, and the recordings are stored as blobs, so
the frames routes have real IR frames and the pipeline's labelled markers.

Small on purpose (about 120 frames each; some 20 s on two cores): one pass gives trajectories
but no stride passes the checks (the first and last stride of a pass are rejected), so the
report is "failed" with its reasons while the viewer has every frame.
"""

from __future__ import annotations

import datetime as dt
import uuid
from pathlib import Path

from telegait.recording import RecordingWriter
from telegait.simulate.calibration import simulate_calibration
from telegait.simulate.config import CalibrationConfig, SceneConfig, SessionConfig
from telegait.simulate.session import simulate_session


def _render(sim, dest: Path) -> Path:
    with RecordingWriter(dest, sim.header) as w:
        for frame in sim.frames():
            w.write_frame(frame.timestamp_us, frame.ir, frame.depth_mm)
    return dest


def seed_recorded_session(ctx, patient_id: str, work: Path, *, seed: int = 1) -> str:
    """Render, store and analyse a calibration and a session of ``patient_id``, recorded a day
    before the patient's first session; returns the session's analysis id."""
    from sqlalchemy import func, select

    from telegait.server.analyses import service as analyses_service
    from telegait.server.analyses.pipeline import Pipeline, load_pipeline
    from telegait.server.core.db import session_scope
    from telegait.server.devices.models import Device
    from telegait.server.recordings.models import Recording, Scene
    from telegait.server.recordings.tasks import calibrate, index_recording

    cal_path = _render(simulate_calibration(CalibrationConfig(
        seed=seed, empty_s=0.5, placing_s=0.4, still_s=0.5)), work / "calibration.tgr")  # fmt: skip
    # The home's camera was replaced after its calibration: the new sensor's hot pixels are not
    # in the scene's empty room, so they are detections that labelling leaves unlabelled (the
    # camera view draws them as rings).
    replaced = SceneConfig(sensor_seed=1)
    ses_path = _render(simulate_session(SessionConfig(
        seed=seed, n_passes=1, static_s=1.0, end_stand_s=0.0, scene=replaced)),
        work / "session.tgr")  # fmt: skip
    real = load_pipeline(ctx.config.pipeline)
    # Analysed as a first session: the seed's subject models are placeholders, not models.
    pipeline = Pipeline(lambda path, scene, _model: real.analyse(path, scene, None),
                        real.calibrate, real.version)  # fmt: skip
    pid = uuid.UUID(patient_id)
    with session_scope(ctx.sessionmaker) as s:
        device = s.scalars(select(Device).where(Device.patient_id == pid)).first()
        first = s.scalar(select(func.min(Recording.recorded_at)).where(Recording.patient_id == pid))
        when = (first or dt.datetime.now(dt.UTC)) - dt.timedelta(days=1)
        recordings = {}
        for kind, path, at in (("calibration", cal_path, when - dt.timedelta(hours=1)),
                               ("session", ses_path, when)):  # fmt: skip
            rec = Recording(patient_id=pid, device_id=device.id, uid=uuid.uuid4().hex, kind=kind,
                            state="complete", recorded_at=at, completed_at=at,
                            size_bytes=path.stat().st_size)  # fmt: skip
            s.add(rec)
            s.flush()
            rec.blob_key = f"recordings/{rec.id}.tgr"
            ctx.blobs.upload_file(rec.blob_key, path)
            index_recording(rec, path)
            recordings[kind] = rec
        scene = Scene(patient_id=pid, recording_id=recordings["calibration"].id, data={})
        s.add(scene)
        calibrate(pipeline, scene, cal_path)
        s.flush()
        analysis = analyses_service.analyse(
            ctx, session=s, recording=recordings["session"], path=ses_path, pipeline=pipeline,
            scene=scene,
        )  # fmt: skip
        return str(analysis.id)
