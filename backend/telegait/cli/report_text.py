"""A GaitReport as a few plain lines for the terminal (the key numbers only)."""

from __future__ import annotations

from collections.abc import Iterable

from telegait.gait.report import GaitReport, Statistic

# (statistic key, label, scale to the printed unit, printed unit)
KEY_PARAMETERS = (
    ("step_length_mm", "step length", 0.1, "cm"),
    ("stride_length_mm", "stride length", 0.1, "cm"),
    ("stance_pct", "stance", 1.0, "% of stride"),
    ("swing_pct", "swing", 1.0, "% of stride"),
    ("double_support_pct", "double support", 1.0, "% of stride"),
)


def _value(stat: Statistic | None, scale: float = 1.0) -> str:
    if stat is None or stat.mean is None:
        return "—"
    sd = f" ± {stat.sd * scale:.1f}" if stat.sd is not None else ""
    return f"{stat.mean * scale:.1f}{sd}"


def report_lines(report: GaitReport) -> Iterable[str]:
    """The report's status, stride counts and key parameters per side."""
    yield f"status: {report.status} (pipeline {report.pipeline_version})"
    for reason in report.reasons:
        yield f"  - {reason}"
    yield f"walking speed  {_value(report.walking_speed_m_s)} m/s"
    yield f"cadence        {_value(report.cadence_steps_min)} steps/min"
    sides = [report.sides[s] for s in ("L", "R") if s in report.sides]
    if not sides:
        return
    yield f"{'':16}" + "".join(f"{'left' if s.side == 'L' else 'right':>18}" for s in sides)
    yield f"{'strides used':16}" + "".join(
        f"{f'{s.n_strides_used} of {s.n_strides_detected}':>18}" for s in sides
    )
    for key, label, scale, unit in KEY_PARAMETERS:
        cells = "".join(f"{_value(s.statistics.get(key), scale):>18}" for s in sides)
        yield f"{label:16}{cells}  {unit}"
    knee = "".join(f"{_value(s.rom_deg.get('knee_flexion')):>18}" for s in sides)
    yield f"{'knee ROM':16}{knee}  deg"
    if report.gps_deg is not None:
        yield f"gait profile score {report.gps_deg:.1f} deg"
