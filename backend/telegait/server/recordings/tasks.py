"""Actors of the recordings domain (run by workers; ids as arguments, state checked first)."""

from __future__ import annotations

import tempfile
import uuid
from pathlib import Path

from sqlalchemy.orm import Session

from telegait.recording import open_recording
from telegait.server.analyses import service as analyses_service
from telegait.server.analyses.pipeline import Pipeline, PipelineUnavailable, load_pipeline
from telegait.server.core.context import ServerContext
from telegait.server.jobs.models import Job
from telegait.server.recordings import service as recordings_service
from telegait.server.recordings.models import Recording, Scene


def index_recording(recording: Recording, path: Path) -> None:
    """Verify every chunk and store the frame count and duration (cheap: no image decoding)."""
    with open_recording(path) as rec:
        rec.verify()
        recording.n_frames = rec.n_frames
        ts = rec.timestamps_us
        recording.duration_s = float(ts[-1] - ts[0]) / 1e6 if len(ts) > 1 else 0.0
        header = rec.header
    if header.kind != recording.kind:
        from telegait.server.jobs.worker import JobFailure

        raise JobFailure(
            f"the agent uploaded a {recording.kind} but the recording's header says {header.kind}"
        )
    return header


def calibrate(pipeline: Pipeline, scene: Scene, path: Path) -> None:
    """Store the pipeline's calibration of the scene (or why there is none), once per version.

    A recording that gives no calibration is not a job failure: the reason is kept and every
    session of this set-up reports it.
    """
    if scene.calibration_version == pipeline.version:
        return
    try:
        scene.calibration, scene.calibration_error = pipeline.calibrate(path), None
    except ValueError as exc:
        scene.calibration, scene.calibration_error = None, str(exc)
    scene.calibration_version = pipeline.version


def process(ctx: ServerContext, *, session: Session, job: Job) -> None:
    """``recordings.process``: index the recording; a calibration becomes the patient's scene
    (calibrated once), a session is analysed with the latest scene and subject model."""
    from telegait.server.jobs.worker import JobFailure

    recording = session.get(Recording, uuid.UUID(str(job.recording_id)))
    if recording is None or recording.state != "complete":
        raise JobFailure("the recording is not completely uploaded")
    force = bool(job.args.get("force"))
    try:
        pipeline = load_pipeline(ctx.config.pipeline)
    except PipelineUnavailable as exc:
        raise JobFailure(str(exc)) from None
    with tempfile.TemporaryDirectory(prefix="telegait-job-") as tmp:
        path = Path(tmp) / "recording.tgr"
        ctx.blobs.download_file(recording.blob_key, path)
        header = index_recording(recording, path)
        if recording.kind == "calibration":
            scene = session.query(Scene).filter_by(recording_id=recording.id).first()
            if scene is None:
                scene = Scene(patient_id=recording.patient_id, recording_id=recording.id,
                              data={"header": header.model_dump(mode="json"),
                                    "n_frames": recording.n_frames})  # fmt: skip
                session.add(scene)
            calibrate(pipeline, scene, path)
            session.flush()
            return
        scene = recordings_service.latest_scene(session=session, patient_id=recording.patient_id)
        if scene is not None and scene.calibration_version != pipeline.version:
            cal_path = Path(tmp) / "calibration.tgr"
            ctx.blobs.download_file(session.get(Recording, scene.recording_id).blob_key,
                                    cal_path)  # fmt: skip
            calibrate(pipeline, scene, cal_path)
        analyses_service.analyse(ctx, session=session, recording=recording, path=path,
                                 pipeline=pipeline, scene=scene, force=force)  # fmt: skip


ACTORS = {"recordings.process": process}
