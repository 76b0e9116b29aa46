"""Database: declarative base with stable constraint names, engines and the request session.

The request dependency commits or rolls back; services only flush. Work that must follow a
commit (enqueueing a job) is registered with :func:`after_commit`.
"""

from __future__ import annotations

import datetime as dt
import select
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, ClassVar

from sqlalchemy import JSON, DateTime, Float, MetaData, create_engine, event
from sqlalchemy.engine import Engine, Result
from sqlalchemy.exc import DisconnectionError
from sqlalchemy.ext.compiler import compiles
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker
from sqlalchemy.sql.functions import FunctionElement
from sqlalchemy.types import TypeDecorator

NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


def utcnow() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


class UTCDateTime(TypeDecorator[dt.datetime]):
    """A timezone-aware UTC datetime on every backend (SQLite stores naive values)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: dt.datetime | None, dialect: Any) -> dt.datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime given to a UTC column")
        return value.astimezone(dt.UTC)

    def process_result_value(self, value: dt.datetime | None, dialect: Any) -> dt.datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=dt.UTC) if value.tzinfo is None else value.astimezone(dt.UTC)

    def result_processor(self, dialect: Any, coltype: Any) -> Any:
        """None on PostgreSQL: its sessions run in UTC (:func:`make_engine`), so psycopg gives a
        timestamptz as a datetime in ``datetime.UTC`` already. A call per value (the dashboard
        reads 50-150 per request) was a tenth of a patient list's API CPU time, measured."""
        if dialect.name == "postgresql":
            return self.impl_instance.result_processor(dialect, coltype)  # the inner one's
        return super().result_processor(dialect, coltype)


class epoch_days(FunctionElement[float]):  # a SQL function, named like one
    """Days since 1970-01-01 UTC of a UTC datetime column, as a float (``t.timestamp() / 86400``
    in Python), in SQL on both backends: lets a query aggregate over time (e.g. a slope)."""

    type = Float()
    name = "epoch_days"
    inherit_cache = True


@compiles(epoch_days, "postgresql")
def _epoch_days_postgresql(element: epoch_days, compiler: Any, **kw: Any) -> str:
    # date_part gives a float; EXTRACT a numeric (slower arithmetic, cast back)
    return f"(date_part('epoch', {compiler.process(element.clauses, **kw)}) / 86400.0)"


@compiles(epoch_days, "sqlite")
def _epoch_days_sqlite(element: epoch_days, compiler: Any, **kw: Any) -> str:
    # UTCDateTime stores naive UTC text there; julianday's day 2440587.5 is the Unix epoch
    return f"(julianday({compiler.process(element.clauses, **kw)}) - 2440587.5)"


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)
    type_annotation_map: ClassVar = {
        dt.datetime: UTCDateTime(),
        dict[str, Any]: JSON,
        list[Any]: JSON,
    }


class IdMixin:
    id: Mapped[uuid.UUID] = mapped_column(primary_key=True, default=uuid.uuid4)


class CreatedMixin:
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


def dict_rows(result: Result[Any]) -> list[dict[str, Any]]:
    """The rows of ``result`` as dicts keyed by column name (``dict(zip(...))`` costs a fifth of
    ``Row._asdict()``, measured: it matters for a page of 50 rows on every dashboard read)."""
    keys = [str(k) for k in result.keys()]  # plain str (SQLAlchemy's are a subclass)
    return [dict(zip(keys, row, strict=True)) for row in result.all()]  # all(): one fetchall


def make_engine(url: str) -> Engine:
    """An engine for ``url``; SQLite gets WAL, foreign keys and a busy timeout for workers."""
    if url.startswith("sqlite"):
        path = url.split(":///", 1)[-1]
        if path and path != ":memory:":
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, connect_args={"timeout": 30, "check_same_thread": False})

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
            cursor = dbapi_connection.cursor()
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.execute("PRAGMA busy_timeout=30000")
            cursor.close()

        return engine
    # TimeZone=UTC: timestamptz values arrive in datetime.UTC (UTCDateTime.result_processor)
    engine = create_engine(url, pool_size=20, max_overflow=20,
                           connect_args={"options": "-c TimeZone=UTC"})  # fmt: skip
    event.listen(engine, "checkout", _refuse_if_ended_by_server)
    return engine


def _refuse_if_ended_by_server(dbapi_connection: Any, _record: Any, _proxy: Any) -> None:
    """The check of a pooled PostgreSQL connection at checkout, instead of ``pool_pre_ping``'s
    ``SELECT 1`` round trip on every request (0.1-0.2 ms of a dashboard read's ~3.4 ms of API
    CPU time, measured).

    An idle connection has nothing to read unless the server wrote to it, which it does when
    it ends the session (a restart, ``pg_terminate_backend``, ``idle_session_timeout``: its
    FATAL notice, then EOF): a readable socket is a connection to replace, and
    ``DisconnectionError`` makes the pool connect afresh. (A server that vanished without a
    word is found at the first query, as ``SELECT 1`` would have found it.)
    """
    try:
        poller = select.poll()
        poller.register(dbapi_connection.fileno(), select.POLLIN)
        ended = bool(poller.poll(0)) or dbapi_connection.closed
    except Exception:  # a closed connection has no fileno
        ended = True
    if ended:
        raise DisconnectionError("the server ended this pooled connection")


def make_sessionmaker(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)


def after_commit(session: Session, callback: Callable[[], None]) -> None:
    """Run ``callback`` once the request's transaction has committed (never on rollback)."""
    session.info.setdefault("after_commit", []).append(callback)


def run_after_commit(session: Session) -> None:
    callbacks = session.info.pop("after_commit", [])
    for callback in callbacks:
        callback()


def commit_session(session: Session) -> None:
    """Commit, then run the after-commit callbacks; a failed commit is rolled back and raised."""
    try:
        session.commit()
    except BaseException:
        rollback_session(session)
        raise
    run_after_commit(session)


def rollback_session(session: Session) -> None:
    """Roll back and forget the after-commit callbacks."""
    session.info.pop("after_commit", None)
    session.rollback()


def end_session(session: Session, *, commit: bool) -> None:
    """Commit (then run the after-commit callbacks) or roll back, and close the session; a
    failed commit is rolled back and raised."""
    try:
        if commit:
            commit_session(session)
        else:
            rollback_session(session)
    finally:
        session.close()


def needs_io(session: Session) -> bool:
    """Ending ``session`` would talk to the database (an open transaction) or run callbacks."""
    return session.in_transaction() or bool(session.info.get("after_commit"))


@contextmanager
def session_scope(factory: Callable[[], Session]) -> Iterator[Session]:
    """Yield a session; commit when the block succeeds, roll back when it raises."""
    session = factory()
    try:
        yield session
    except BaseException:
        end_session(session, commit=False)
        raise
    end_session(session, commit=True)
