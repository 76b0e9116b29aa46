"""Fixtures of the server tests: databases built by ``alembic upgrade head`` (SQLite and the
real PostgreSQL on this machine), each test in a rolled-back transaction, a TestClient.

PostgreSQL: ``TELEGAIT_TEST_PG_URL`` (default ``postgresql+psycopg://postgres@127.0.0.1:5432``);
a fresh database ``telegait_test_<random>`` is created and dropped. Set
``TELEGAIT_TEST_PG=0`` to skip the PostgreSQL runs.
"""

from __future__ import annotations

import os
import secrets
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import create_engine, event, text
from sqlalchemy.orm import Session

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from fastapi.testclient import TestClient  # noqa: E402

from telegait.config import ServerSettings, Settings  # noqa: E402
from telegait.server.core import migrate  # noqa: E402
from telegait.server.core.context import ServerContext  # noqa: E402
from telegait.server.core.db import run_after_commit, session_scope  # noqa: E402
from telegait.server.core.deps import get_session  # noqa: E402
from telegait.server.main import create_app  # noqa: E402

PG_BASE = os.environ.get("TELEGAIT_TEST_PG_URL", "postgresql+psycopg://postgres@127.0.0.1:5432")
PIPELINE_STUB = "pipeline_stub:analyse_recording"


def pg_available() -> bool:
    if os.environ.get("TELEGAIT_TEST_PG", "1") == "0":
        return False
    try:
        engine = create_engine(f"{PG_BASE}/postgres")
        with engine.connect():
            pass
        engine.dispose()
        return True
    except Exception:
        return False


def create_pg_database() -> str:
    name = f"telegait_test_{secrets.token_hex(4)}"
    admin = create_engine(f"{PG_BASE}/postgres", isolation_level="AUTOCOMMIT")
    with admin.connect() as c:
        c.execute(text(f'CREATE DATABASE "{name}"'))
    admin.dispose()
    return f"{PG_BASE}/{name}"


def drop_pg_database(url: str) -> None:
    name = url.rsplit("/", 1)[1]
    admin = create_engine(f"{PG_BASE}/postgres", isolation_level="AUTOCOMMIT")
    with admin.connect() as c:
        c.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
    admin.dispose()


@pytest.fixture(params=["sqlite", "postgresql"])
def empty_url(request, tmp_path) -> Iterator[str]:
    """An empty database (no migration applied), one per backend, dropped after the test."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'empty.db'}"
        return
    if not pg_available():
        pytest.skip("PostgreSQL is not reachable")
    url = create_pg_database()
    yield url
    drop_pg_database(url)


@pytest.fixture(scope="session", params=["sqlite", "postgresql"])
def database_url(request, tmp_path_factory) -> Iterator[str]:
    """A migrated database (head), one per backend, shared by the session's tests."""
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path_factory.mktemp('db') / 'test.db'}"
        migrate.upgrade(url)
        yield url
        return
    if not pg_available():
        pytest.skip("PostgreSQL is not reachable at " + PG_BASE)
    url = create_pg_database()
    try:
        migrate.upgrade(url)
        yield url
    finally:
        drop_pg_database(url)


def server_settings(tmp: Path, **changes) -> Settings:
    values = dict(environment="test", blob_url=(tmp / "blobs").as_uri(), queue_url="memory://",
                  pipeline=PIPELINE_STUB, device_rate_per_s=1000.0, device_burst=1000)  # fmt: skip
    values.update(changes)
    return Settings(data_dir=tmp, server=ServerSettings(**values))


@pytest.fixture
def ctx(database_url, tmp_path) -> Iterator[ServerContext]:
    context = ServerContext.from_settings(server_settings(tmp_path, database_url=database_url))
    yield context
    context.close()


@pytest.fixture
def db(ctx) -> Iterator[Session]:
    """A session in a transaction rolled back after the test (commits become savepoints).

    pysqlite emits no BEGIN of its own before a SAVEPOINT, so the RELEASE of the first
    "commit" would commit for real and rows would leak into later tests: SQLAlchemy's recipe
    (driver autocommit, an explicit BEGIN) makes the outer transaction real on SQLite too.
    """
    engine = ctx.engine
    if engine.dialect.name == "sqlite":

        @event.listens_for(engine, "connect")
        def _no_driver_transactions(dbapi_connection, _record) -> None:
            dbapi_connection.isolation_level = None

        @event.listens_for(engine, "begin")
        def _begin(conn) -> None:
            conn.exec_driver_sql("BEGIN")

    connection = engine.connect()
    outer = connection.begin()
    session = Session(bind=connection, join_transaction_mode="create_savepoint",
                      expire_on_commit=False)  # fmt: skip
    yield session
    session.close()
    outer.rollback()
    connection.close()


@pytest.fixture
def app(ctx, db):
    application = create_app(ctx)

    def override() -> Iterator[Session]:
        try:
            yield db
            db.commit()
            run_after_commit(db)
        except BaseException:
            db.rollback()
            db.info.pop("after_commit", None)
            raise

    application.dependency_overrides[get_session] = override
    return application


@pytest.fixture
def client(app) -> Iterator[TestClient]:
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


class Clinic:
    """A clinic with an admin and a clinician, logged in through the API."""

    def __init__(self, client: TestClient, db: Session, name: str) -> None:
        from telegait.server.accounts import service as accounts_service

        self.client = client
        clinic = accounts_service.create_clinic(session=db, name=name)
        self.id = clinic.id
        tag = secrets.token_hex(3)
        self.admin_email = f"admin-{tag}@{name.lower()}.test"
        self.clinician_email = f"doc-{tag}@{name.lower()}.test"
        accounts_service.create_user(
            session=db,
            clinic_id=clinic.id,
            email=self.admin_email,
            name="Admin",
            role="admin",
            password="admin-password-1",
        )
        accounts_service.create_user(
            session=db,
            clinic_id=clinic.id,
            email=self.clinician_email,
            name="Doc",
            role="clinician",
            password="doc-password-1",
        )
        db.commit()
        self.admin = self.login(self.admin_email, "admin-password-1")
        self.clinician = self.login(self.clinician_email, "doc-password-1")

    def login(self, email: str, password: str) -> dict[str, str]:
        r = self.client.post("/api/v1/auth/login", json={"email": email, "password": password})
        assert r.status_code == 200, r.text
        return {"Authorization": f"Bearer {r.json()['access_token']}"}

    def patient(self, ref: str = "p-1", name: str = "Ada Walker") -> str:
        r = self.client.post(
            "/api/v1/patients",
            headers=self.clinician,
            json={"ref": ref, "display_name": name, "height_mm": 1700.0},
        )
        assert r.status_code == 201, r.text
        return r.json()["id"]

    def pair(self, patient_id: str, name: str = "living-room") -> str:
        r = self.client.post(f"/api/v1/patients/{patient_id}/pairing-codes",
                             headers=self.clinician)  # fmt: skip
        assert r.status_code == 201, r.text
        r = self.client.post(
            "/api/v1/pairing/exchange", json={"code": r.json()["code"], "device_name": name}
        )
        assert r.status_code == 201, r.text
        return r.json()["token"]


@pytest.fixture
def clinic(client, db) -> Clinic:
    return Clinic(client, db, "Alpha")


@pytest.fixture
def other_clinic(client, db) -> Clinic:
    return Clinic(client, db, "Beta")


@pytest.fixture
def live_ctx(tmp_path) -> Iterator[ServerContext]:
    """A context on a fresh migrated SQLite file whose commits are real (for worker tests)."""
    url = f"sqlite:///{tmp_path / 'live.db'}"
    migrate.upgrade(url)
    context = ServerContext.from_settings(
        server_settings(tmp_path, database_url=url, job_retry_backoff_s=0.0, job_max_attempts=2)
    )
    yield context
    context.close()


@pytest.fixture
def live_client(live_ctx) -> Iterator[TestClient]:
    with TestClient(create_app(live_ctx), raise_server_exceptions=False) as c:
        yield c


@pytest.fixture
def live_clinic(live_client, live_ctx) -> Clinic:
    with session_scope(live_ctx.sessionmaker) as s:
        return Clinic(live_client, s, "Live")


@pytest.fixture
def other_clinic_live(live_client, live_ctx) -> Clinic:
    with session_scope(live_ctx.sessionmaker) as s:
        return Clinic(live_client, s, "Gamma")


def _simulated(dest, sim) -> None:
    from telegait.recording import RecordingWriter

    if dest.exists():
        return
    part = dest.with_suffix(".part")
    with RecordingWriter(part, sim.header, fsync=False) as w:
        for frame in sim.frames():
            w.write_frame(frame.timestamp_us, frame.ir, frame.depth_mm)
    part.rename(dest)


@pytest.fixture(scope="session")
def simulated_home(request, tmp_path_factory):
    """A short simulated calibration and session (seeded: kept in pytest's cache between runs,
    rendering them takes tens of seconds)."""
    from telegait.simulate import (
        CalibrationConfig,
        SessionConfig,
        simulate_calibration,
        simulate_session,
    )

    cache = getattr(request.config, "cache", None)
    folder = cache.mkdir("telegait-server-sim-v2") if cache else tmp_path_factory.mktemp("sim")
    cal, ses = folder / "calibration.tgr", folder / "session.tgr"
    _simulated(cal, simulate_calibration(CalibrationConfig(empty_s=0.4, placing_s=0.6,
                                                           still_s=0.5)))  # fmt: skip
    _simulated(ses, simulate_session(SessionConfig(static_s=1.0, n_passes=1, end_stand_s=0)))
    return cal, ses
