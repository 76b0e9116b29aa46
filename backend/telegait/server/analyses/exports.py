"""Exports of an analysis: strides as CSV, the report as JSON, trajectories as TRC and C3D,
and FHIR R4 Observations of the gait parameters."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from typing import Any

import numpy as np

from telegait.gait.trajectories import MarkerTrajectories

# No LOINC term for these gait-laboratory parameters was verified (the "Walking speed" terms
# found are 24-hour activity aggregates), so every code is in TeleGait's own code system.
LOCAL_CODE_SYSTEM = "urn:telegait:gait-parameter"
FHIR_PARAMETERS = {
    "walking_speed_m_s": ("walking-speed", "Walking speed", "m/s", "m/s"),
    "step_length_mm": ("step-length", "Step length (mean of both sides)", "mm", "mm"),
    "cadence_steps_min": ("cadence", "Cadence", "steps/min", "/min"),
    "double_support_pct": ("double-support", "Double support (% of gait cycle)", "%", "%"),
    "step_length_si_pct": ("step-length-asymmetry", "Step length symmetry index", "%", "%"),
}


def strides_csv(report: dict[str, Any]) -> str:
    """One row per stride: side, pass, events (s), acceptance and every stride value."""
    strides = report.get("strides", [])
    value_names = sorted({k for s in strides for k in s.get("values", {})})
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(["side", "pass_index", "heel_strike_s", "toe_off_s", "next_heel_strike_s",
                     "accepted", "rejection_reasons", *value_names])  # fmt: skip
    for s in strides:
        writer.writerow([
            s["side"], s["pass_index"], s["heel_strike_s"], s.get("toe_off_s"),
            s["next_heel_strike_s"], s["accepted"], "; ".join(s.get("rejection_reasons", [])),
            *[s.get("values", {}).get(n) for n in value_names],
        ])  # fmt: skip
    return out.getvalue()


def trc(tr: MarkerTrajectories, name: str) -> str:
    """OpenSim TRC (tab separated, millimetres; missing samples left empty)."""
    n_frames, n_markers = tr.xyz_mm.shape[:2]
    rate_hz = (n_frames - 1) / float(tr.t_s[-1] - tr.t_s[0])
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
        "\tOrigNumFrames",
        f"{rate_hz:.6g}\t{rate_hz:.6g}\t{n_frames}\t{n_markers}\tmm\t{rate_hz:.6g}\t1\t{n_frames}",
        "Frame#\tTime\t" + "\t\t\t".join(tr.marker_names) + "\t\t",
        "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(n_markers)),
        "",
    ]
    for f in range(n_frames):
        cells = ["" if not np.isfinite(v) else f"{v:.3f}" for v in tr.xyz_mm[f].ravel()]
        lines.append(f"{f + 1}\t{tr.t_s[f] - tr.t_s[0]:.5f}\t" + "\t".join(cells))
    return "\n".join(lines) + "\n"


def c3d(tr: MarkerTrajectories, report: dict[str, Any]) -> bytes:
    """C3D with labelled marker points (mm) and heel-strike/toe-off events (ezc3d)."""
    import ezc3d

    n_frames, n_markers = tr.xyz_mm.shape[:2]
    rate_hz = (n_frames - 1) / float(tr.t_s[-1] - tr.t_s[0])
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [rate_hz]
    c["parameters"]["POINT"]["LABELS"]["value"] = list(tr.marker_names)
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    points = np.ones((4, n_markers, n_frames))
    xyz = np.transpose(tr.xyz_mm, (2, 1, 0))
    points[:3] = np.nan_to_num(xyz, nan=0.0)
    c["data"]["points"] = points
    residuals = np.where(np.isfinite(xyz[0]), 0.0, -1.0)[np.newaxis]
    c["data"]["meta_points"]["residuals"] = residuals
    c["data"]["meta_points"]["camera_masks"] = np.zeros((7, n_markers, n_frames), dtype=bool)
    events = []
    for side_key, side in report.get("sides", {}).items():
        context = "Right" if side_key == "R" else "Left"
        events += [(context, "Foot Strike", t) for t in side.get("heel_strike_s", [])]
        events += [(context, "Foot Off", t) for t in side.get("toe_off_s", [])]
    events.sort(key=lambda e: e[2])
    for context, label, t_s in events:
        c.add_event(time=[0, float(t_s - tr.t_s[0])], context=context, label=label)
    fd, path = tempfile.mkstemp(suffix=".c3d")
    os.close(fd)
    try:
        c.write(path)
        with open(path, "rb") as f:
            return f.read()
    finally:
        os.unlink(path)


def fhir_bundle(analysis: Any, patient: Any, base_url: str) -> dict[str, Any]:
    """A FHIR R4 collection Bundle with one Observation per gait parameter that has a value."""
    entries = []
    when = analysis.recorded_at.isoformat()
    for column, (code, display, unit, ucum) in FHIR_PARAMETERS.items():
        value = getattr(analysis, column)
        if value is None:
            continue
        obs_id = f"{analysis.id}-{code}"
        entries.append({
            "fullUrl": f"{base_url}/Observation/{obs_id}",
            "resource": {
                "resourceType": "Observation",
                "id": obs_id,
                "status": "amended" if analysis.original_report is not None else "final",
                "category": [{"coding": [{
                    "system": "http://terminology.hl7.org/CodeSystem/observation-category",
                    "code": "exam", "display": "Exam"}]}],
                "code": {"coding": [{"system": LOCAL_CODE_SYSTEM, "code": code,
                                     "display": display}], "text": display},
                "subject": {"reference": f"Patient/{patient.id}", "display": patient.ref},
                "effectiveDateTime": when,
                "valueQuantity": {"value": round(float(value), 4), "unit": unit,
                                  "system": "http://unitsofmeasure.org", "code": ucum},
                "method": {"text": f"TeleGait markerless-home gait analysis, pipeline "
                                   f"{analysis.pipeline_version}"},
                "device": {"display": "Kinect v2 depth camera with retro-reflective markers"},
            },
        })  # fmt: skip
    return {"resourceType": "Bundle", "type": "collection", "entry": entries}
