"""The capture commands: record, calibrate, import, simulate, progress."""

from __future__ import annotations

import datetime as dt
import json
import shutil
from pathlib import Path
from typing import Annotated

import typer

from telegait.params import PipelineParams
from telegait_agent import recorder, service
from telegait_agent.config import AgentPaths, load_credentials
from telegait_agent.errors import AgentError
from telegait_agent.quality import QualityMonitor, QualityParams
from telegait_agent.sources import open_source
from telegait_agent.sources.importer import import_path
from telegait_agent.spool import Spool
from telegait_agent.ui import AgentEnv, ExitStatus

SourceOpt = Annotated[str, typer.Option("--source", help="kinect, simulator or replay:PATH")]
PLANE_WORDS = {
    "uninitialised": "Place the four floor markers at the corners of the walking area.",
    "move_left": "Move the camera a little to its left.",
    "move_right": "Move the camera a little to its right.",
    "tilt_up": "Tilt the camera up a little.",
    "tilt_down": "Tilt the camera down a little.",
    "pan_left": "Turn the camera a little to its left.",
    "pan_right": "Turn the camera a little to its right.",
    "replace_markers": "Put the floor markers back at the corners of the rectangle, with "
    "nothing else shiny in view.",
    "done": "The camera is well placed. Keep everything still.",
}


def _scene(paths: AgentPaths):
    if not paths.scene.exists():
        return None
    from telegait.gait.calibration import SceneCalibration

    return SceneCalibration.load(paths.scene)


def _prescribed_passes(env: AgentEnv, given: int | None) -> int:
    """From the option, else the clinic (cached for offline days), else 3."""
    if given is not None:
        return given
    cache = env.paths.root / "prescription.json"
    try:
        rx = service.prescription(load_credentials(env.paths))
        cache.write_text(json.dumps({"passes_per_session": rx.passes_per_session,
                                     "sessions_per_week": rx.sessions_per_week}))  # fmt: skip
        return rx.passes_per_session
    except AgentError:
        if cache.exists():
            return int(json.loads(cache.read_text())["passes_per_session"])
        return 3


def _queue(env: AgentEnv, path: Path, *, kind: str, source: str, recorded_at: str | None = None):
    entry = Spool(env.paths).add(path, kind=kind, source=source, recorded_at=recorded_at)
    return entry


def register(app: typer.Typer, env_of, exit_cls) -> None:
    @app.command("record")
    def record_cmd(
        ctx: typer.Context,
        source: SourceOpt = "kinect",
        passes: Annotated[int | None, typer.Option(min=1, max=20, help="Walks along the line "
                                                   "(default: what your clinic set).")] = None,
        static_s: Annotated[float, typer.Option("--static", min=0.5, max=30,
                                                help="Seconds standing still.")] = 3.0,
        tries: Annotated[int, typer.Option(min=1, max=5, help="Attempts offered.")] = 3,
        min_strides: Annotated[int, typer.Option(min=0, help="Strides needed.")] = 1,
        send_anyway: Annotated[bool, typer.Option(help="Queue the session even if the checks "
                                                  "fail.")] = False,
    ) -> None:  # fmt: skip
        """Record a walking session, with checks, and queue it for sending.

        Example: ``telegait-agent record`` (or ``--source simulator`` for a demonstration)
        """
        env = env_of(ctx)
        paths = env.paths
        n_passes = _prescribed_passes(env, passes)
        scene = _scene(paths)
        for attempt in range(1, tries + 1):
            with open_source(source, n_passes=n_passes, static_s=static_s) as src:
                monitor = QualityMonitor.for_scene(
                    src.camera.to_model(),
                    n_passes,
                    scene,
                    params=QualityParams(min_strides=min_strides),
                )

                def observe(frame, phase, monitor=monitor):
                    monitor.observe_frame(frame.ir, frame.depth_mm, phase, frame.index,
                                          frame.timestamp_us)  # fmt: skip

                plan = recorder.Plan(n_passes=n_passes, static_s=static_s)
                with env.progress("Recording") as bar:
                    result = recorder.record(
                        src, paths, plan, observe, kind="session",
                        done=lambda m=monitor: m.report().n_passes >= n_passes,
                        static_ok=monitor.markers_visible, guide=env.say, on_progress=bar,
                    )  # fmt: skip
            report = monitor.report()
            if report.ok or send_anyway:
                entry = _queue(env, result.path, kind="session", source=source,
                               recorded_at=result.recorded_at)  # fmt: skip
                env.result({"uid": entry.uid, "n_frames": result.n_frames, "quality_ok": report.ok,
                            "problems": [p.code for p in report.problems],
                            "n_passes": report.n_passes},
                           "The session is saved and will be sent to your clinic "
                           "(run: telegait-agent sync).")  # fmt: skip
                return
            held = paths.root / "held"
            held.mkdir(exist_ok=True)
            kept = held / result.path.name
            shutil.move(result.path, kept)
            for p in report.problems:
                env.say(p.message)
            if attempt < tries and env.ask_yes("Would you like to try again now?"):
                continue
            env.result({"uid": None, "quality_ok": False, "kept": str(kept),
                        "problems": [{"code": p.code, "message": p.message}
                                     for p in report.problems]},
                       "The session was not sent. It is kept on this computer; you can try "
                       "again whenever you like.")  # fmt: skip
            raise exit_cls(ExitStatus.QUALITY)

    @app.command("calibrate")
    def calibrate_cmd(
        ctx: typer.Context,
        source: SourceOpt = "kinect",
        max_s: Annotated[float, typer.Option("--max", min=1, help="Give up after seconds.")] = 120,
    ) -> None:
        """Set up the camera with the four floor markers; the result is saved and sent.

        Example: ``telegait-agent calibrate``
        """
        from telegait.gait.calibration import CalibrationError, calibrate_scene
        from telegait.gait.plane_status import MarkersInView, plane_status
        from telegait.mocap.pipeline import process_frame
        from telegait.recording import open_recording

        env = env_of(ctx)
        params = PipelineParams()
        state = {"mocap": None, "plane": None, "status": None, "done_frames": 0}
        with open_source(source, kind="calibration") as src:
            camera = src.camera.to_model()

            def observe(frame, phase):
                markers, state["mocap"] = process_frame(
                    frame.ir, frame.depth_mm, camera, params, state["mocap"], index=frame.index
                )
                view = MarkersInView(markers.uv_px, markers.centre_xyz_mm)
                status, state["plane"] = plane_status(view, camera, state["plane"],
                                                      params.calibration)  # fmt: skip
                if status != state["status"]:
                    state["status"] = status
                    env.say(PLANE_WORDS[status.value])
                state["done_frames"] = state["done_frames"] + 1 if status.value == "done" else 0

            plan = recorder.Plan(max_walk_s=max_s)
            with env.progress("Setting up") as bar:
                result = recorder.record(src, env.paths, plan, observe, kind="calibration",
                                         done=lambda: state["done_frames"] >= 60,
                                         guide=env.say, on_progress=bar)  # fmt: skip
        try:
            with open_recording(result.path) as rec:
                scene = calibrate_scene(rec.iter_frames(), camera, params)
        except CalibrationError as exc:
            result.path.unlink()
            raise AgentError(f"The set-up did not work: {exc}. Please try again.") from None
        scene.save(env.paths.scene)
        entry = _queue(env, result.path, kind="calibration", source=source,
                       recorded_at=result.recorded_at)  # fmt: skip
        env.result({"uid": entry.uid, "walking_line_length_mm": scene.walking_line_length_mm,
                    "depth_residual_mm": scene.depth_residual_mm,
                    "last_status": state["status"].value if state["status"] else None},
                   f"The camera is set up: the walking line is "
                   f"{scene.walking_line_length_mm / 1000:.1f} m long. It will be sent to your "
                   "clinic.")  # fmt: skip

    @app.command("import")
    def import_cmd(
        ctx: typer.Context,
        path: Annotated[Path, typer.Argument(help="A kinect-v2-frames/1 folder or a ROS bag.")],
        kind: Annotated[str, typer.Option(help="session or calibration (ROS bags)")] = "session",
    ) -> None:
        """Import a recording made elsewhere and queue it for sending.

        Example: ``telegait-agent import ~/walk-2024-05-01/``
        """
        env = env_of(ctx)
        dest = env.paths.work / f"import-{dt.datetime.now(dt.UTC):%Y%m%dT%H%M%S%f}.tgr"
        try:
            with env.progress("Importing") as bar:
                import_path(path, dest, kind=kind, on_progress=bar)
        except BaseException:
            dest.unlink(missing_ok=True)
            raise
        entry = _queue(env, dest, kind=kind, source=f"import:{path}")
        env.result({"uid": entry.uid, "size_bytes": entry.meta.size_bytes},
                   f"Imported {path.name}; it will be sent to your clinic.")  # fmt: skip

    @app.command("simulate")
    def simulate_cmd(
        ctx: typer.Context,
        kind: Annotated[str, typer.Option(help="session or calibration")] = "session",
        seed: Annotated[int, typer.Option(help="Random seed of the simulated walker.")] = 0,
        passes: Annotated[int, typer.Option(min=1, max=20)] = 3,
        static_s: Annotated[float, typer.Option("--static", min=0.5, max=30)] = 3.0,
    ) -> None:
        """Render a simulated session and queue it like a real one (for demonstrations).

        Example: ``telegait-agent simulate --passes 2 && telegait-agent sync``
        """
        from telegait_agent.sources.simulator import SimulatorSource

        env = env_of(ctx)
        with SimulatorSource(kind=kind, seed=seed, n_passes=passes, static_s=static_s) as src:
            with env.progress("Simulating") as bar:
                result = recorder.record(src, env.paths, recorder.Plan(n_passes=passes),
                                         lambda frame, phase: None, kind=kind,
                                         on_progress=bar)  # fmt: skip
        entry = _queue(env, result.path, kind=kind, source="simulator",
                       recorded_at=result.recorded_at)  # fmt: skip
        env.result(
            {"uid": entry.uid, "n_frames": result.n_frames},
            f"A simulated {kind} of {result.n_frames} frames is queued for sending.",
        )

    @app.command("progress")
    def progress_cmd(ctx: typer.Context) -> None:
        """Your recent results and sessions done this week, in plain words.

        Example: ``telegait-agent progress``
        """
        env = env_of(ctx)
        creds = load_credentials(env.paths)
        rx = service.prescription(creds)
        week_ago = dt.datetime.now(dt.UTC) - dt.timedelta(days=7)
        done = 0
        for line in Spool(env.paths).uploaded():
            when = line.get("uploaded_at") or ""
            if line.get("kind") == "session" and when >= week_ago.isoformat(timespec="seconds"):
                done += 1
        items = service.results(creds)
        lines = [f"This week you have sent {done} of the {rx.sessions_per_week} sessions your "
                 "clinic asked for."]  # fmt: skip
        if items is None:
            lines.append("Your walking results are not available from the clinic yet.")
        for it in (items or [])[:5]:
            speed, step = it.get("walking_speed_m_s"), it.get("step_length_m")
            day = str(it.get("recorded_at", ""))[:10]
            if speed is not None:
                words = f"{day}: you walked at {speed:.2f} metres per second"
                if step is not None:
                    words += f", with steps of {step * 100:.0f} cm"
                lines.append(words + ".")
        env.result({"sessions_this_week": done, "sessions_per_week": rx.sessions_per_week,
                    "passes_per_session": rx.passes_per_session, "results": items},
                   "\n".join(lines))  # fmt: skip
