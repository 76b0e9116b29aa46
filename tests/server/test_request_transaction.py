"""One thread-pool call per request (core/deps.py, TransactionRoute): the caller is verified in
the request's transaction just before the route runs, the route gets a Principal, and the
transaction (with the read's audit row) is committed before the answer; nothing about a token
is cached, so a revocation or a logout takes effect at the next request of any process."""

from __future__ import annotations

import asyncio
import datetime as dt
import uuid
from concurrent.futures import ThreadPoolExecutor

import pytest
from fastapi import APIRouter
from fastapi.routing import APIRoute
from sqlalchemy import select, update
from test_dashboard_routes import _seed_sessions

from telegait.server.accounts.models import User, UserSession
from telegait.server.analyses.models import Analysis
from telegait.server.audit.models import AuditEvent
from telegait.server.core.db import after_commit, session_scope
from telegait.server.core.deps import DbSession, ReadPatients, TransactionRoute
from telegait.server.core.security import Principal
from telegait.server.main import create_app


def _api_routes(routes) -> list:
    """Every route of the app, through the included routers (FastAPI keeps them nested)."""
    out = []
    for route in routes:
        nested = getattr(route, "original_router", None)
        out += _api_routes(nested.routes) if nested is not None else [route]
    return out


def test_every_api_route_is_a_transaction_route(app):
    routes = [r for r in _api_routes(app.router.routes) if isinstance(r, APIRoute)]
    api = [r for r in routes if r.path.startswith("/api/")]
    assert len(api) > 30
    assert [r.path for r in api if not isinstance(r, TransactionRoute)] == []


def _call(app, method: str, path: str, headers: list[tuple[bytes, bytes]], order: list[str]):
    async def receive():
        return {"type": "http.request", "body": b"", "more_body": False}

    async def send(message):
        order.append(message["type"] if message["type"] != "http.response.start"
                     else f"start {message['status']}")  # fmt: skip

    scope = {
        "type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": method,
        "scheme": "http", "path": path, "raw_path": path.encode(), "query_string": b"",
        "root_path": "", "client": ("127.0.0.1", 1), "server": ("t", 80), "headers": headers,
    }  # fmt: skip
    # In a thread of its own: another test's event loop may be running in this one.
    with ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, app(scope, receive, send)).result()


@pytest.mark.parametrize("kind", ["sync", "async"])
def test_a_route_gets_a_verified_principal_and_commits_before_the_answer(
    live_ctx, live_client, live_clinic, kind
):
    app = create_app(live_ctx)
    order: list[object] = []
    router = APIRouter(route_class=TransactionRoute)

    if kind == "sync":

        @router.post("/test-tx")
        def route(principal: ReadPatients, session: DbSession) -> dict:
            order.append(principal)
            after_commit(session, lambda: order.append("committed"))
            return {}
    else:

        @router.post("/test-tx")
        async def route(principal: ReadPatients, session: DbSession) -> dict:
            order.append(principal)
            after_commit(session, lambda: order.append("committed"))
            return {}

    app.include_router(router)
    app.router.routes.insert(0, app.router.routes.pop())  # before the dashboard's catch-all
    token = live_clinic.clinician["Authorization"].encode()
    _call(app, "POST", "/test-tx", [(b"authorization", token)], order)
    principal, *rest = order
    assert isinstance(principal, Principal) and principal.clinic_id == live_clinic.id
    assert rest == ["committed", "start 200", "http.response.body"]

    order.clear()
    _call(app, "POST", "/test-tx", [(b"authorization", b"Bearer tgs_not-a-token")], order)
    assert order == ["start 401", "http.response.body"]  # the route never ran


def test_an_api_process_runs_requests_on_api_threads_threads(tmp_path, database_url):
    from anyio import to_thread
    from fastapi.testclient import TestClient

    from telegait.server.core.context import ServerContext
    from tests.server.conftest import server_settings

    ctx = ServerContext.from_settings(server_settings(tmp_path, database_url=database_url,
                                                      api_threads=3))  # fmt: skip
    app = create_app(ctx)
    seen: list[float] = []

    @app.get("/test-threads")
    async def threads() -> dict:
        seen.append(to_thread.current_default_thread_limiter().total_tokens)
        return {}

    app.router.routes.insert(0, app.router.routes.pop())
    try:
        with TestClient(app) as c:
            assert c.get("/test-threads").status_code == 200
    finally:
        ctx.close()
    assert seen == [3]


def test_a_revoked_or_expired_session_or_a_deactivated_user_is_refused_at_the_next_request(
    live_ctx, live_client, live_clinic
):
    now = dt.datetime.now(dt.UTC)
    live = UserSession.revoked_at.is_(None)
    changes = [
        update(UserSession).where(live).values(revoked_at=now),
        update(UserSession).where(live).values(expires_at=now - dt.timedelta(seconds=1)),
        update(User).where(User.email == live_clinic.clinician_email).values(active=False),
    ]
    for change in changes:
        headers = live_clinic.login(live_clinic.clinician_email, "doc-password-1")
        assert live_client.get("/api/v1/patients", headers=headers).status_code == 200
        with session_scope(live_ctx.sessionmaker) as s:  # committed as another process would
            s.execute(change)
        assert live_client.get("/api/v1/patients", headers=headers).status_code == 401, change


def test_logout_is_refused_at_the_next_request(client, clinic):
    headers = clinic.login(clinic.clinician_email, "doc-password-1")
    assert client.get("/api/v1/patients/summary", headers=headers).status_code == 200
    assert client.post("/api/v1/auth/logout", headers=headers).status_code == 204
    r = client.get("/api/v1/patients/summary", headers=headers)
    assert r.status_code == 401 and r.json()["error"] == "unauthorized"
    assert client.get("/api/v1/patients/summary", headers=clinic.clinician).status_code == 200


def test_refused_credentials_answer_401_or_403_before_invalid_parameters_422(client, clinic):
    bad_limit = {"limit": 0}
    headers = clinic.login(clinic.clinician_email, "doc-password-1")
    assert client.get("/api/v1/patients", headers=headers, params=bad_limit).status_code == 422
    assert client.post("/api/v1/auth/logout", headers=headers).status_code == 204
    for who in (headers, {"Authorization": "Bearer tgs_unknown"}, {"X-API-Key": "tgk_unknown"}):
        r = client.get("/api/v1/patients", headers=who, params=bad_limit)
        assert r.status_code == 401 and r.json()["error"] == "unauthorized", who
    r = client.post("/api/v1/users", headers=clinic.clinician, json={"email": "x"})
    assert r.status_code == 403 and r.json()["error"] == "forbidden"
    r = client.post("/api/v1/users", headers=clinic.admin, json={"email": "x"})
    assert r.status_code == 422 and r.json()["error"] == "validation_error"


def test_each_dashboard_read_writes_its_audit_row(client, db, clinic):
    pid = clinic.patient()
    _seed_sessions(db, pid, [0.8, 0.9])
    analysis = db.scalar(select(Analysis.id).where(Analysis.patient_id == uuid.UUID(pid)))
    user = db.scalar(select(User.id).where(User.email == clinic.clinician_email))

    def audited(path: str, params: dict | None = None) -> list[tuple]:
        before = set(db.scalars(select(AuditEvent.id)))
        r = client.get(path, headers=clinic.clinician, params=params)
        assert r.status_code == 200, r.text
        rows = db.execute(select(AuditEvent.actor_type, AuditEvent.actor_id, AuditEvent.action,
                                 AuditEvent.patient_id, AuditEvent.resource_id)
                          .where(AuditEvent.id.not_in(before))).all()  # fmt: skip
        return [tuple(row) for row in rows]

    me, patient = ("user", user), uuid.UUID(pid)
    assert audited("/api/v1/patients") == [(*me, "patient.list", None, None)]
    assert audited(f"/api/v1/patients/{pid}/trends", {"parameter": "walking_speed_m_s"}) == [
        (*me, "analysis.trend", patient, None)]  # fmt: skip
    assert audited(f"/api/v1/analyses/{analysis}") == [
        (*me, "analysis.read", patient, str(analysis))]  # fmt: skip
    assert audited("/api/v1/patients/summary") == [(*me, "patient.caseload", None, None)]


def test_each_hot_read_answers_exactly_what_its_response_model_gives(client, db, clinic):
    """The hot reads encode plain dicts themselves (core/responses.py): each body must be
    byte for byte what pydantic writes for the route's response model, no field more or less,
    no int for a float, the same datetimes."""
    from pydantic import TypeAdapter

    from telegait.server.analyses.schemas import AnalysisHead, TrendOut
    from telegait.server.patients.schemas import CaseloadPage, PatientPage

    pid = clinic.patient()
    _seed_sessions(db, pid, [0.8, None, 0.9, 1.0, 1.1, 0.7, 0.7, 0.6, 0.6],
                   failed_last="calibration: too few markers")  # fmt: skip
    clinic.patient("n-1", "Nina None")  # no session: nulls and flags
    analysis = db.scalar(select(Analysis.id).where(Analysis.patient_id == uuid.UUID(pid)))
    reads = [
        ("/api/v1/patients", {}, PatientPage),
        ("/api/v1/patients/summary", {}, CaseloadPage),
        ("/api/v1/patients/summary", {"trend_sessions": 20}, CaseloadPage),
        (f"/api/v1/patients/{pid}/trends", {"parameter": "walking_speed_m_s"}, TrendOut),
        (f"/api/v1/patients/{pid}/trends", {"parameter": "n_strides_used"}, TrendOut),
        (f"/api/v1/patients/{pid}/trends", {"parameter": "reasons.0"}, TrendOut),
    ]
    for path, params, model in reads:
        body = client.get(path, headers=clinic.clinician, params=params).content
        adapter = TypeAdapter(model)
        assert adapter.dump_json(adapter.validate_json(body)) == body, (path, params)
    body = client.get(f"/api/v1/analyses/{analysis}", headers=clinic.clinician).content
    head = TypeAdapter(AnalysisHead)
    assert body.startswith(head.dump_json(head.validate_json(body))[:-1] + b',"report":')


def test_a_trend_checks_the_clinic_and_bounds_in_one_query(client, db, clinic, other_clinic):
    pid = clinic.patient()
    now = dt.datetime.now(dt.UTC).replace(microsecond=0)
    at = [now - dt.timedelta(days=d) for d in (3, 2, 1)]
    _seed_sessions(db, pid, [0.7, 0.8, 0.9], at=at)
    url = f"/api/v1/patients/{pid}/trends"

    def values(**params) -> list:
        r = client.get(url, headers=clinic.clinician,
                       params={"parameter": "walking_speed_m_s", **params})  # fmt: skip
        assert r.status_code == 200, r.text
        return [p["value"] for p in r.json()["points"]]

    assert values() == [0.7, 0.8, 0.9]
    assert values(since=at[1].isoformat(), until=at[2].isoformat()) == [0.8]
    assert values(since=now.isoformat()) == []
    # A bound without a time zone is UTC (it was a 500: naive against aware timestamps).
    naive = {"since": at[1].replace(tzinfo=None).isoformat(),
             "until": at[2].replace(tzinfo=None).isoformat()}  # fmt: skip
    assert values(**naive) == [0.8]
    empty = clinic.patient("e-1", "Eli Empty")
    r = client.get(f"/api/v1/patients/{empty}/trends", headers=clinic.clinician,
                   params={"parameter": "sides.R.statistics.stance_pct.mean"})  # fmt: skip
    assert r.status_code == 200 and r.json() == {
        "parameter": "sides.R.statistics.stance_pct.mean", "points": []}  # fmt: skip
    for who in (other_clinic.clinician,):
        r = client.get(url, headers=who, params={"parameter": "walking_speed_m_s"})
        assert r.status_code == 404 and r.json()["detail"] == "no such patient"


def test_postgresql_sessions_read_timestamps_in_utc(db):
    if db.get_bind().dialect.name != "postgresql":
        pytest.skip("PostgreSQL only: the session time zone")
    from telegait.server.accounts.models import Clinic

    assert db.connection().exec_driver_sql("SHOW TimeZone").scalar() == "UTC"
    at = dt.datetime(2026, 3, 29, 1, 30, tzinfo=dt.timezone(dt.timedelta(hours=2)))
    db.add(Clinic(name="tz", created_at=at))
    db.flush()
    read = db.connection().execute(select(Clinic.created_at).where(Clinic.name == "tz")).scalar()
    assert read == at and read.tzinfo is dt.UTC


def test_a_pooled_connection_the_server_ended_is_replaced_at_checkout(database_url):
    """make_engine checks a pooled connection's socket at checkout (no SELECT 1 per request):
    one the server terminated is replaced, a live one is reused."""
    if not database_url.startswith("postgresql"):
        pytest.skip("PostgreSQL only: the check of its pooled connections")
    import time

    from sqlalchemy import create_engine

    from telegait.server.core.db import make_engine

    engine, admin = make_engine(database_url), create_engine(database_url)
    try:
        backend = "SELECT pg_backend_pid()"
        with engine.connect() as c:
            first = c.exec_driver_sql(backend).scalar()
        with engine.connect() as c:
            assert c.exec_driver_sql(backend).scalar() == first  # reused, no reconnect
        with admin.connect() as c:
            assert c.exec_driver_sql(f"SELECT pg_terminate_backend({first})").scalar()
        time.sleep(0.3)  # the terminated backend's FATAL notice reaches the pooled socket
        with engine.connect() as c:
            second = c.exec_driver_sql(backend).scalar()
        assert second != first
    finally:
        engine.dispose()
        admin.dispose()
