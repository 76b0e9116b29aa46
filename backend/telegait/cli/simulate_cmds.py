"""``telegait simulate session|calibration``: render simulated Kinect v2 recordings."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Literal

import typer

from telegait.cli.common import echo, progress
from telegait.recording import RecordingWriter
from telegait.simulate import (
    CalibrationConfig,
    RealismConfig,
    SessionConfig,
    simulate_calibration,
    simulate_session,
)
from telegait.simulate.preview import preview

app = typer.Typer(help="Render simulated Kinect v2 recordings with exact ground truth.")

Dest = Annotated[Path, typer.Argument(help="The .tgr recording to create.")]
Seed = Annotated[
    int | None, typer.Option(help="Random seed (default 0); the same seed renders the same frames.")
]
Ideal = Annotated[bool, typer.Option(help="Turn every sensor effect off (noise-free frames).")]
PreviewDir = Annotated[
    Path | None, typer.Option(help="Also write PNG previews of a few frames to this folder.")
]
ConfigFile = Annotated[
    Path | None,
    typer.Option(
        "--config",
        help="JSON file with any simulator settings (SessionConfig or CalibrationConfig fields); "
        "the command-line options above override it.",
    ),
]


def _config_values(path: Path | None) -> dict:
    if path is None:
        return {}
    try:
        values = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"cannot read simulator settings from {path}: {exc}") from None
    if not isinstance(values, dict):
        raise ValueError(f"{path} must hold a JSON object of simulator settings")
    return values


def _given(options: dict) -> dict:
    """The options the user gave: ``None`` values (and groups left empty) dropped."""
    given = {}
    for key, value in options.items():
        if isinstance(value, dict):
            value = _given(value)
        if value is not None and value != {}:
            given[key] = value
    return given


def _merged(base: dict, overrides: dict) -> dict:
    """``base`` with ``overrides`` applied, nested dicts merged key by key."""
    merged = dict(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merged(merged[key], value)
        else:
            merged[key] = value
    return merged


def truth_path(recording: Path) -> Path:
    """Where the ground truth of a simulated recording is kept: beside it, never inside."""
    return recording.with_name(recording.stem + ".truth.npz")


def write_simulation(sim, dest: Path, preview_dir: Path | None) -> None:
    """Render every frame of ``sim`` into ``dest`` and its truth beside it."""
    if dest.exists():
        raise FileExistsError(f"{dest} exists; choose another name or delete it first")
    with progress(f"rendering {dest.name}") as on_progress, RecordingWriter(dest, sim.header) as w:
        for frame in sim.frames():
            w.write_frame(frame.timestamp_us, frame.ir, frame.depth_mm)
            on_progress(frame.index + 1, sim.n_frames)
    sim.truth.save(truth_path(dest))
    if preview_dir is not None:
        step = max(1, sim.n_frames // 4)
        preview(sim, preview_dir, frames=list(range(0, sim.n_frames, step)))
        echo(f"previews in {preview_dir}")
    echo(f"wrote {dest} ({sim.n_frames} frames) and its ground truth {truth_path(dest)}")


@app.command("session")
def session(
    dest: Dest,
    seed: Seed = None,
    gait: Annotated[
        Literal["normal", "hemiparetic"] | None, typer.Option(help="Walking pattern (normal).")
    ] = None,
    passes: Annotated[int | None, typer.Option(min=1, max=20, help="Walking passes (3).")] = None,
    speed_m_s: Annotated[float | None, typer.Option(help="Walking speed, m/s (1.0).")] = None,
    cadence: Annotated[float | None, typer.Option(help="Cadence, steps/min (105).")] = None,
    marker_radius_mm: Annotated[
        float | None, typer.Option(help="Marker radius, mm (12.5 = 25 mm markers).")
    ] = None,
    interferer: Annotated[
        bool | None, typer.Option(help="A reflective object on the back wall.")
    ] = None,
    ideal: Ideal = False,
    preview_dir: PreviewDir = None,
    config: ConfigFile = None,
) -> None:
    """Simulate a home session: a static stand, then walking passes.

    Example: telegait simulate session walk.tgr --seed 3 --gait hemiparetic --passes 4
    """
    options = _given(
        {
            "seed": seed,
            "gait": gait,
            "n_passes": passes,
            "walking": {"speed_m_s": speed_m_s, "cadence_steps_min": cadence},
            "markers": {"radius_mm": marker_radius_mm},
            "scene": {"interferer": interferer},
            "realism": RealismConfig.ideal().model_dump() if ideal else None,
        }
    )
    values = _merged(_config_values(config), options)
    write_simulation(simulate_session(SessionConfig.model_validate(values)), dest, preview_dir)


@app.command("calibration")
def calibration(
    dest: Dest,
    seed: Seed = None,
    ideal: Ideal = False,
    preview_dir: PreviewDir = None,
    config: ConfigFile = None,
) -> None:
    """Simulate a scene calibration: the empty scene, then four floor markers, one at a time.

    Example: telegait simulate calibration home-scene.tgr --seed 3
    """
    options = _given(
        {"seed": seed, "realism": RealismConfig.ideal().model_dump() if ideal else None}
    )
    values = _merged(_config_values(config), options)
    write_simulation(simulate_calibration(CalibrationConfig.model_validate(values)), dest,
                     preview_dir)  # fmt: skip
