"""``telegait calibrate``, ``markers`` and ``analyse``: the paper's analyser toolbox."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from telegait.cli.common import echo, progress
from telegait.cli.report_text import report_lines
from telegait.gait.calibration import SceneCalibration, calibrate_scene
from telegait.gait.model import SubjectModel
from telegait.gait.pipeline import analyse_session
from telegait.mocap.markers_io import write_markers
from telegait.mocap.pipeline import detect_recording
from telegait.params import PipelineParams
from telegait.recording import open_recording

Calibration = Annotated[
    Path,
    typer.Option(
        "--calibration",
        help="The home's scene: a file written by `telegait calibrate`, or the calibration "
        "recording itself (calibrated on the fly).",
    ),
]


def load_scene(path: Path) -> SceneCalibration:
    """A scene file (``telegait-scene/1`` JSON) as is, or a calibration recording calibrated."""
    if path.is_file() and path.suffix == ".json":
        return SceneCalibration.load(path)
    with open_recording(path) as rec, progress(f"calibrating from {path.name}") as on_progress:
        n = rec.n_frames
        return calibrate_scene(
            rec.iter_frames(),
            rec.header.camera_model(),
            PipelineParams(),
            on_progress=lambda p: on_progress(p.frame_index + 1, n),
        )


def calibrate(
    src: Annotated[Path, typer.Argument(help="A calibration recording (.tgr or frame folder).")],
    out: Annotated[Path, typer.Option("--out", help="The scene file to write (.json).")],
) -> None:
    """Calibrate a home's scene (Alg. 4): floor plane, walking line, depth correction, w, r_b.

    Example: telegait calibrate home-scene.tgr --out scene.json
    """
    scene = load_scene(src)
    scene.save(out)
    echo(f"wrote {out}")
    echo(
        f"  walking line {scene.walking_line_length_mm / 1000:.2f} m, depth correction "
        f"x{scene.depth_scale:.4f} {scene.depth_bias_mm:+.1f} mm (residual "
        f"{scene.depth_residual_mm:.1f} mm), w {scene.initial_threshold_ir:.0f}, "
        f"r_b {scene.base_radius_px:.2f} px"
    )


def markers(
    src: Annotated[Path, typer.Argument(help="A recording (.tgr or frame folder).")],
    out: Annotated[Path, typer.Option("--out", help="The JSON-lines file to write.")],
    calibration: Annotated[
        Path | None,
        typer.Option(help="The home's scene (scene file or calibration recording)."),
    ] = None,
) -> None:
    """Detect and locate the markers of every frame (Algs. 1-3) as JSON lines.

    Example: telegait markers walk.tgr --calibration scene.json --out walk-markers.jsonl
    """
    params = PipelineParams()
    if calibration is not None:
        params = load_scene(calibration).pipeline_params(params)
    with open_recording(src) as rec:
        camera = rec.header.camera_model()
        with progress(f"detecting markers in {src.name}") as on_progress, out.open("x") as f:
            n = rec.n_frames
            found = detect_recording(
                rec.iter_frames(), camera, params, on_progress=lambda k: on_progress(k, n)
            )
            n_written = write_markers(f, found, camera, params)
    echo(f"wrote {out} ({n_written} frames)")


def analyse(
    src: Annotated[Path, typer.Argument(help="A session recording (.tgr or frame folder).")],
    calibration: Calibration,
    model: Annotated[
        Path | None, typer.Option(help="The patient's stored subject model (JSON).")
    ] = None,
    save_model: Annotated[
        Path | None, typer.Option(help="Write this session's updated subject model here.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the full GaitReport.")] = False,
) -> None:
    """Analyse a walking session: labelled markers, gait events, kinematics, report.

    Example: telegait analyse walk.tgr --calibration scene.json --json > report.json
    """
    scene = load_scene(calibration)
    stored = SubjectModel.model_validate_json(model.read_text()) if model else None
    with open_recording(src) as rec, progress(f"analysing {src.name}"):
        result = analyse_session(rec, scene, stored)
    if save_model is not None and result.model is not None:
        save_model.write_text(result.model.model_dump_json(indent=2))
    if as_json:
        echo(json.dumps(json.loads(result.report.model_dump_json()), indent=2))
        return
    for line in report_lines(result.report):
        echo(line)


def register(app: typer.Typer) -> None:
    app.command("calibrate")(calibrate)
    app.command("markers")(markers)
    app.command("analyse")(analyse)
