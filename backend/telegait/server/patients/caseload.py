"""The caseload: every patient of a page with what a clinician scans for, in a fixed number of
queries (not per patient).

Flags, most serious first (docs/service.md, "Caseload summary"):

- ``failed``: the last session recording failed (its job, or its analysis), with the reason;
- ``decline`` / ``improve``: the mean walking speed of the last 3 sessions differs from the
  mean of the first 5 (the baseline) by more than the minimal detectable change for that
  baseline speed (:func:`speed_mdc_m_s`);
- ``none-recorded`` / ``adherence``: no session yet, or fewer than 75 % of the prescribed
  sessions in the last ``ADHERENCE_DAYS`` days.

The speed statistics are read from :class:`PatientSpeedSummary`, kept by triggers on the
analyses (docs/service.md, "The speed summary"), not aggregated per request.
"""

from __future__ import annotations

import datetime as dt
import functools
from typing import Any

from sqlalchemy import bindparam, case, func, select, true
from sqlalchemy.orm import Session, aliased

from telegait.server.analyses.models import Analysis
from telegait.server.audit import service as audit_service
from telegait.server.core.db import UTCDateTime, dict_rows, utcnow
from telegait.server.core.security import Principal
from telegait.server.jobs.models import Job
from telegait.server.patients import service as patients_service
from telegait.server.patients.models import PatientSpeedSummary, Prescription
from telegait.server.patients.service import ONE
from telegait.server.recordings.models import Recording

ADHERENCE_DAYS = 28
ADHERENCE_MIN_PCT = 75.0
BASELINE_N, RECENT_N = 5, 3
# PatientSpeedSummary's means are of the first BASELINE_N and last RECENT_N speeds, its trend
# slope over the last DEFAULT_TREND_N; it keeps the last TREND_MAX_N for other lengths
# (trend_sessions). The same numbers as its triggers' (migration 7e2b4c9d1a53).
DEFAULT_TREND_N, TREND_MAX_N = 10, 100


def _recording_columns(patient_id: Any) -> tuple[Any, ...]:
    """Per patient: the sessions since the bound parameters ``since_7d`` and ``since_28d``
    (``n7``, ``n28``: counts on the (patient_id, kind, recorded_at) index) and the last session
    recording (``last_rec_id``, by ``recorded_at``, which every upload sets: the agent's time or
    the upload's start). Correlated subqueries, evaluated for the page's patients only: a
    third of the PostgreSQL time of a window over all their recordings. The last one is a
    backward scan of that index that stops at its first row; ordered by
    ``coalesce(recorded_at, created_at)``, it read and sorted all the patient's recordings (a
    fifth of a caseload call's PostgreSQL CPU time, measured)."""
    rc = aliased(Recording, name="rc")  # short names: see _statement
    mine = (rc.patient_id == patient_id, rc.kind == "session")

    def since(name: str) -> Any:
        after = rc.recorded_at >= bindparam(name, type_=UTCDateTime)
        return select(func.count()).where(*mine, after).scalar_subquery()

    last = select(rc.id).where(*mine, rc.recorded_at.is_not(None))
    last = last.order_by(rc.recorded_at.desc(), rc.id).limit(ONE)
    return (since("since_7d").label("n7"), since("since_28d").label("n28"),
            last.scalar_subquery().label("last_rec_id"))  # fmt: skip


def _failure_columns(recording_id: Any) -> tuple[Any, ...]:
    """Why the recording ``recording_id`` failed: ``job_error``, the error of its latest job if
    that failed (else null), and its failed current analysis (``failed_analysis_id``) with
    that analysis's ``failed_reasons`` (subqueries on the recording_id indexes)."""
    j, fa = aliased(Job, name="j"), aliased(Analysis, name="fa")  # short names: see _statement
    job_error = case((j.state == "failed", func.coalesce(j.last_error, "unknown reason")))
    failed = (fa.recording_id == recording_id, fa.current == true(), fa.status == "failed")
    return (
        select(job_error).where(j.recording_id == recording_id)
        .order_by(j.created_at.desc(), j.id).limit(ONE).scalar_subquery().label("job_error"),
        select(fa.id).where(*failed).limit(ONE).scalar_subquery().label("failed_analysis_id"),
        select(fa.report["reasons"]).where(*failed).limit(ONE).scalar_subquery()
        .label("failed_reasons"),
    )  # fmt: skip


def _failed_reason(row: dict[str, Any]) -> str | None:
    """The latest job's error when that job failed, else the failed analysis's reasons."""
    if row["job_error"] is not None:
        return row["job_error"]
    if row["failed_analysis_id"] is not None:
        return "; ".join(row["failed_reasons"] or []) or "unknown reason"
    return None


def slope_from_sums(
    k: int, sx: float, sy: float, sxx: float, sxy: float, x_min: float, x_max: float
) -> float | None:
    """Least-squares slope of ``k`` points (x, y) from their sums (of x, y, x*x, x*y): the
    covariance over the variance of x; None for fewer than 2 distinct x."""
    if k < 2 or x_min == x_max:
        return None
    den = sxx - sx * sx / k
    return None if den <= 0 else (sxy - sx * sy / k) / den


def trend_slope_per_day(points: list[list[float]]) -> float | None:
    """Least-squares slope (m/s per day) of ``[epoch days, m/s]`` pairs in time order; x is
    taken from the last time (the slope does not depend on the origin; near the values, the
    sums lose no precision)."""
    t_last = points[-1][0]
    sx = sy = sxx = sxy = 0.0
    for t, y in points:
        x = t - t_last
        sx, sy, sxx, sxy = sx + x, sy + y, sxx + x * x, sxy + x * y
    return slope_from_sums(len(points), sx, sy, sxx, sxy, points[0][0] - t_last, 0.0)


def speed_mdc_m_s(baseline_m_s: float) -> float:
    """MDC95 of comfortable walking speed after stroke for a baseline speed, m/s: 0.10 below
    0.4 m/s, 0.15 for 0.4-0.8, 0.18 above 0.8. Lewek MD, Sykes R. Minimal detectable change for
    gait speed depends on baseline speed in individuals with chronic stroke. J Neurol Phys Ther
    2019;43(2):122-127 (abstract); the dashboard's ``speedMdc`` (src/lib/clinical.ts) is the same.
    """
    if baseline_m_s < 0.4:
        return 0.10
    return 0.15 if baseline_m_s <= 0.8 else 0.18


def flags(
    *, failed_reason: str | None, change: float | None, mdc_m_s: float | None,
    any_session: bool, done_28d: int, prescribed_28d: int,
) -> list[dict[str, Any]]:  # fmt: skip
    out = []
    if failed_reason:
        out.append({"kind": "failed", "severity": 3,
                    "text": f"Last session failed: {failed_reason}"})  # fmt: skip
    if change is not None and mdc_m_s is not None and change < -mdc_m_s:
        text = f"Walking speed down {-change:.2f} m/s (MDC {mdc_m_s:.2f})"
        out.append({"kind": "decline", "severity": 3, "text": text})
    pct = 100.0 * done_28d / prescribed_28d if prescribed_28d else 100.0
    if not any_session:
        out.append({"kind": "none-recorded", "severity": 2, "text": "No session recorded yet"})
    elif pct < ADHERENCE_MIN_PCT:
        out.append({"kind": "adherence", "severity": 2,
                    "text": f"{done_28d} of {prescribed_28d} prescribed sessions in "
                            f"{ADHERENCE_DAYS} days"})  # fmt: skip
    if change is not None and mdc_m_s is not None and change > mdc_m_s:
        text = f"Walking speed up {change:.2f} m/s (MDC {mdc_m_s:.2f})"
        out.append({"kind": "improve", "severity": 0, "text": text})
    return sorted(out, key=lambda f: -f["severity"])


# the columns of a caseload row that a CaseloadItem has as they are
ITEM_COLUMNS = ("id", "ref", "display_name", "height_mm", "birth_year", "sex", "created_at",
                "n_sessions", "last_session_at", "last_walking_speed_m_s",
                "last_recording_at")  # fmt: skip


@functools.cache
def _statement(search: bool, stored_trend: bool) -> Any:
    """The caseload page's query (built once per kind: building it costs more CPU than
    running it): the page (a CTE) with its patients' last recordings, joined with their
    speed summary (with its stored trend slope, or with its last speeds for a trend of
    another length: parsing them costs more than the rest) and prescriptions, and why the
    last recording failed.

    Kept under psycopg's 4096 characters for a statement whose parsing it caches."""
    page = patients_service.page_subquery(search=search, cte=True)
    # materialised: inlined, PostgreSQL would run the last-recording subquery once per use
    p = (
        select(*page.c, *patients_service.latest_columns(page), *_recording_columns(page.c.id))
        .cte("p").prefix_with("MATERIALIZED", dialect="postgresql")
    )  # fmt: skip
    last, s = p.c.last_rec_id, PatientSpeedSummary
    last_at = select(Recording.recorded_at)
    return (
        select(*p.c, s.n_speeds, s.baseline_m_s, s.recent_m_s,
               s.trend_slope_m_s_per_day if stored_trend else s.last_speeds,
               last_at.where(Recording.id == last).scalar_subquery().label("last_recording_at"),
               *_failure_columns(last), Prescription.sessions_per_week)
        .select_from(p)
        .outerjoin(PatientSpeedSummary, s.patient_id == p.c.id)
        .outerjoin(Prescription, Prescription.patient_id == p.c.id)
        .order_by(p.c.display_name, p.c.id)
    )  # fmt: skip


def caseload(
    *, session: Session, principal: Principal, q: str | None, limit: int, offset: int,
    trend_sessions: int,
) -> tuple[list[dict[str, Any]], int]:  # fmt: skip
    """One page of the clinic's patients with their caseload fields (CaseloadItem), in one
    query (:func:`_statement`); ``trend_sessions`` at most TREND_MAX_N."""
    if not 2 <= trend_sessions <= TREND_MAX_N:
        raise ValueError(f"trend_sessions must be 2..{TREND_MAX_N}, got {trend_sessions}")
    stored_trend = trend_sessions == DEFAULT_TREND_N
    now = utcnow()
    params = patients_service.page_params(clinic_id=principal.clinic_id, q=q, limit=limit,
                                          offset=offset)  # fmt: skip
    # a Core execution on the session's connection: no ORM result handling
    rows = dict_rows(session.connection().execute(_statement(bool(q), stored_trend), {
        **params, "since_7d": now - dt.timedelta(days=7),
        "since_28d": now - dt.timedelta(days=ADHERENCE_DAYS),
    }))  # fmt: skip
    total = patients_service.page_total(session, rows, params)
    default_rx = patients_service.DEFAULT_PRESCRIPTION["sessions_per_week"]
    items = []
    for r in rows:
        per_week = default_rx if r["sessions_per_week"] is None else r["sessions_per_week"]
        prescribed = round(per_week * ADHERENCE_DAYS / 7)
        recorded = r["last_rec_id"] is not None
        done = r["n28"] if recorded else 0
        change, mdc, slope = None, None, None
        if r["n_speeds"] is not None:
            if r["n_speeds"] >= BASELINE_N + RECENT_N:
                baseline = r["baseline_m_s"]
                change, mdc = r["recent_m_s"] - baseline, speed_mdc_m_s(baseline)
            if stored_trend:
                per_day = r["trend_slope_m_s_per_day"]
            else:
                per_day = trend_slope_per_day(r["last_speeds"][-trend_sessions:])
            slope = None if per_day is None else 30 * per_day
        failed = _failed_reason(r) if recorded else None
        items.append({
            **{k: r[k] for k in ITEM_COLUMNS}, "last_failed_reason": failed,
            "walking_speed_slope_m_s_per_month": slope,
            "walking_speed_change_m_s": change,
            "walking_speed_mdc_m_s": mdc,
            "sessions_7d": r["n7"] if recorded else 0, "sessions_28d": done,
            "sessions_per_week": per_week,
            "adherence_pct": 100.0 * done / prescribed if prescribed else 100.0,
            "flags": flags(failed_reason=failed, change=change, mdc_m_s=mdc,
                           any_session=recorded, done_28d=done, prescribed_28d=prescribed),
        })  # fmt: skip
    audit_service.record(session=session, actor=principal, action="patient.caseload",
                         detail={"n": len(rows), "offset": offset})  # fmt: skip
    return items, total
