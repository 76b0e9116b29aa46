"""``telegait import``, ``export`` and ``info``: moving recordings between formats."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from telegait.cli.common import echo, progress
from telegait.recording import (
    NativeRecording,
    NotARecordingError,
    export_frames_folder,
    import_frames_folder,
    import_rosbag,
    open_recording,
)
from telegait.recording.frames_folder import is_frames_folder
from telegait.recording.rosbag import DEFAULT_DEPTH_TOPIC, DEFAULT_INFO_TOPIC, DEFAULT_IR_TOPIC

Src = Annotated[Path, typer.Argument(help="Recording to read: a .tgr file or a frame folder.")]


def _is_rosbag(path: Path) -> bool:
    return (path.is_file() and path.suffix == ".bag") or (path / "metadata.yaml").is_file()


def import_(
    src: Annotated[
        Path,
        typer.Argument(help="A kinect-v2-frames/1 folder, a ROS 1 .bag or a ROS 2 bag folder."),
    ],
    dest: Annotated[Path, typer.Argument(help="The native .tgr recording to create.")],
    ir_topic: Annotated[str, typer.Option(help="ROS bags: IR image topic.")] = DEFAULT_IR_TOPIC,
    depth_topic: Annotated[str, typer.Option(help="ROS bags: depth topic.")] = DEFAULT_DEPTH_TOPIC,
    info_topic: Annotated[str, typer.Option(help="ROS bags: camera_info.")] = DEFAULT_INFO_TOPIC,
    serial: Annotated[str, typer.Option(help="ROS bags: the device serial.")] = "unknown",
) -> None:
    """Convert a frame folder or a kinect2_bridge ROS bag to the native format.

    Example: telegait import session-frames/ session.tgr
    """
    with progress(f"importing {src.name}") as on_progress:
        if is_frames_folder(src):
            import_frames_folder(src, dest, on_progress=on_progress)
        elif _is_rosbag(src):
            import_rosbag(
                src, dest, ir_topic=ir_topic, depth_topic=depth_topic, info_topic=info_topic,
                serial=serial, on_progress=on_progress,
            )  # fmt: skip
        else:
            raise NotARecordingError(
                f"{src} is neither a kinect-v2-frames/1 folder (with session.json) nor a ROS bag"
            )
    echo(f"wrote {dest}")


def export(
    src: Src,
    dest: Annotated[Path, typer.Argument(help="The kinect-v2-frames/1 folder to create.")],
) -> None:
    """Write a recording out as a kinect-v2-frames/1 folder of 16-bit PNGs.

    Example: telegait export session.tgr session-frames/
    """
    with progress(f"exporting {src.name}") as on_progress:
        export_frames_folder(src, dest, on_progress=on_progress)
    echo(f"wrote {dest}")


def info(
    src: Src,
    as_json: Annotated[bool, typer.Option("--json", help="Machine-readable output.")] = False,
    verify: Annotated[bool, typer.Option(help="Check every chunk's checksum.")] = False,
) -> None:
    """Describe a recording: camera, frames, duration, phases.

    Example: telegait info session.tgr --verify
    """
    with open_recording(src) as rec:
        if verify and isinstance(rec, NativeRecording):
            with progress("verifying chunks") as on_progress:
                rec.verify(on_progress=on_progress)
        t_us = rec.timestamps_us
        duration_s = float(t_us[-1] - t_us[0]) / 1e6 if len(t_us) else 0.0
        gaps = np.diff(t_us) if len(t_us) > 1 else np.array([0])
        summary = {
            "path": str(src),
            "format": "native" if isinstance(rec, NativeRecording) else "kinect-v2-frames/1",
            "n_frames": rec.n_frames,
            "duration_s": round(duration_s, 3),
            "max_frame_gap_ms": round(float(gaps.max()) / 1e3, 3),
            "verified": bool(verify and isinstance(rec, NativeRecording)),
            **json.loads(rec.header.model_dump_json()),
        }
    if as_json:
        echo(json.dumps(summary, indent=2))
        return
    cam = summary["camera"]
    echo(f"{summary['path']}: {summary['format']}, {summary['kind']}")
    echo(f"  device   {summary['device']['model']} serial {summary['device']['serial']}")
    echo(
        f"  camera   {cam['width']}x{cam['height']} fx {cam['fx']:.3f} fy {cam['fy']:.3f} "
        f"cx {cam['cx']:.3f} cy {cam['cy']:.3f} k1 {cam['k1']:.4f} k2 {cam['k2']:.4f} "
        f"k3 {cam['k3']:.4f} p1 {cam['p1']:.2e} p2 {cam['p2']:.2e}"
    )
    echo(
        f"  frames   {summary['n_frames']} at {summary['fps']:g} fps, "
        f"{summary['duration_s']:.2f} s, longest gap {summary['max_frame_gap_ms']:.1f} ms"
    )
    for phase in summary["phases"]:
        echo(f"  phase    {phase['name']:<12} frames {phase['start_frame']}-{phase['end_frame']}")
    if summary["verified"]:
        echo("  checksums verified")


def register(app: typer.Typer) -> None:
    app.command("import")(import_)
    app.command("export")(export)
    app.command("info")(info)
