"""Request dependencies: the session (commits or rolls back), principals and scopes, and the
route class that runs a sync route's whole transaction in one thread-pool call."""

from __future__ import annotations

import functools
import inspect
from collections.abc import AsyncIterator, Callable
from typing import Annotated, Any

import anyio
from fastapi import Depends, Header, Request
from fastapi.routing import APIRoute
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from telegait.server.core.context import ServerContext
from telegait.server.core.db import commit_session, end_session, needs_io, rollback_session
from telegait.server.core.errors import AppError, Forbidden, Unauthorized
from telegait.server.core.security import DevicePrincipal, Principal


async def get_ctx(request: Request) -> ServerContext:
    """Async (it does no I/O): FastAPI runs a sync dependency in its thread pool, a hop that
    costs every request CPU time for nothing."""
    return request.app.state.ctx


async def get_session(request: Request) -> AsyncIterator[Session]:
    """One transaction per request: committed when the route returns, rolled back on error.

    Scoped to the route function (``scope="function"``): the commit happens before the
    response is sent. With FastAPI's default ("request") it ran after, so a client's next
    request could arrive before the commit and miss what the answer said exists, and a failed
    commit was never reported.

    Async: creating a session does no I/O (it connects at its first query). A sync route of a
    :class:`TransactionRoute` commits in its own thread-pool call, so here the session only
    has to be closed (no I/O, no thread hop); a transaction still open (an async route) is
    ended in the thread pool, shielded from cancellation so the connection always goes back
    to the pool.
    """
    session = request.app.state.ctx.sessionmaker()
    try:
        yield session
    except BaseException:
        await _end(session, commit=False)
        raise
    await _end(session, commit=True)


async def _end(session: Session, *, commit: bool) -> None:
    if not needs_io(session):
        end_session(session, commit=commit)
        return
    with anyio.CancelScope(shield=True):
        await run_in_threadpool(end_session, session, commit=commit)


Ctx = Annotated[ServerContext, Depends(get_ctx)]
DbSession = Annotated[Session, Depends(get_session, scope="function")]


def _bearer(authorization: str | None) -> str | None:
    if authorization and authorization.lower().startswith("bearer "):
        return authorization[7:].strip() or None
    return None


class Credentials:
    """The bearer token or API key a request carries and the scope its route requires, not yet
    verified: :meth:`verify` looks it up (and checks the scope) in the request's transaction.

    A :class:`TransactionRoute` verifies it in the route's own thread-pool call, just before
    the route function runs, which then gets the :class:`Principal`; the route never sees the
    credentials. (Looking it up in a dependency costs a thread hop of its own.) A request
    whose parameters are invalid is refused first for its credentials, as when they were
    verified in a dependency (:func:`refusal_before_validation`).
    """

    __slots__ = ("api_key", "scope", "secret_key", "session", "token")

    def __init__(self, *, session: Session, secret_key: bytes, token: str | None,
                 api_key: str | None, scope: str | None = None) -> None:  # fmt: skip
        self.session, self.secret_key = session, secret_key
        self.token, self.api_key, self.scope = token, api_key, scope

    def requiring(self, scope: str) -> Credentials:
        return Credentials(session=self.session, secret_key=self.secret_key, token=self.token,
                           api_key=self.api_key, scope=scope)  # fmt: skip

    def refusal(self) -> AppError | None:
        """Why these credentials are refused (401, 403), or None."""
        try:
            self.verify()
        except (Unauthorized, Forbidden) as exc:
            return exc
        return None

    def verify(self) -> Principal:
        """The clinic user or integration: 401 unless live, 403 without the scope."""
        from telegait.server.accounts import service as accounts_service

        if self.token:
            principal = accounts_service.principal_for_session(
                session=self.session, secret_key=self.secret_key, token=self.token
            )
        else:
            principal = accounts_service.principal_for_api_key(
                session=self.session, secret_key=self.secret_key, key=self.api_key or ""
            )
        if principal is None:
            raise Unauthorized("the token or API key is invalid, expired or revoked")
        if self.scope is not None and not principal.has(self.scope):
            raise Forbidden(f"this requires the scope {self.scope!r}")
        return principal


async def get_principal(
    request: Request,
    session: DbSession,
    authorization: Annotated[str | None, Header(include_in_schema=False)] = None,
    x_api_key: Annotated[str | None, Header(include_in_schema=False)] = None,
) -> Credentials:
    """The clinic user (``Authorization: Bearer``) or integration (``X-API-Key``) calling, as
    :class:`Credentials` that the route verifies (a request with neither is refused here)."""
    token = _bearer(authorization)
    if not token and not x_api_key:
        raise Unauthorized("log in, or send an API key in X-API-Key")
    secret_key = request.app.state.ctx.config.secret_key  # not Ctx: a dependency level less
    credentials = Credentials(session=session, secret_key=secret_key, token=token,
                              api_key=None if token else x_api_key)  # fmt: skip
    request.scope[_CREDENTIALS] = credentials  # for refusal_before_validation
    return credentials


_CREDENTIALS = "telegait.credentials"


async def refusal_before_validation(request: Request) -> AppError | None:
    """The 401 or 403 that a request with invalid parameters (422) gets instead when its
    credentials are refused, as when they were verified before the parameters: a caller
    that may not call the route learns nothing of it. Looked up in the request's session,
    ended again after (in the thread pool: only on that error path)."""
    credentials = request.scope.get(_CREDENTIALS)
    if not isinstance(credentials, Credentials):
        return None

    def look_up() -> AppError | None:
        try:
            return credentials.refusal()
        finally:
            rollback_session(credentials.session)

    return await run_in_threadpool(look_up)


def require(scope: str) -> Callable[..., Any]:
    """A dependency giving the principal, refusing it (403) without ``scope``."""

    async def dependency(
        request: Request, credentials: Annotated[Credentials, Depends(get_principal)]
    ) -> Any:
        scoped = credentials.requiring(scope)
        request.scope[_CREDENTIALS] = scoped  # for refusal_before_validation
        return scoped

    dependency.__name__ = f"require_{scope.replace(':', '_')}"
    return dependency


def get_device(
    ctx: Ctx,
    session: DbSession,
    request: Request,
    authorization: Annotated[str | None, Header(include_in_schema=False)] = None,
) -> DevicePrincipal:
    """The capture agent calling with its device token (and its rate limit)."""
    from telegait.server.devices import service as devices_service

    token = _bearer(authorization)
    if not token:
        raise Unauthorized("send the device token as Authorization: Bearer <token>")
    device = devices_service.device_for_token(
        session=session, secret_key=ctx.config.secret_key, token=token
    )
    if device is None:
        raise Unauthorized("the device token is invalid or was revoked; pair the agent again")
    request.app.state.rate_limiter.check(str(device.device_id))
    return device


ReadPatients = Annotated[Principal, Depends(require("patients:read"))]
WritePatients = Annotated[Principal, Depends(require("patients:write"))]
ReadReports = Annotated[Principal, Depends(require("reports:read"))]
WriteReports = Annotated[Principal, Depends(require("reports:write"))]
WriteDevices = Annotated[Principal, Depends(require("devices:write"))]
Admin = Annotated[Principal, Depends(require("admin"))]
AnyPrincipal = Annotated[Principal, Depends(get_principal)]
Device = Annotated[DevicePrincipal, Depends(get_device)]


def _request_session(kwargs: dict[str, Any]) -> Session | None:
    """The request's session among the route's arguments (every dependency of a request
    shares one), or None."""
    for value in kwargs.values():
        if isinstance(value, Session):
            return value
        if isinstance(value, Credentials):
            return value.session
    return None


def _verify(kwargs: dict[str, Any]) -> None:
    """Replace the route arguments that are :class:`Credentials` by their verified principal."""
    for name, value in kwargs.items():
        if isinstance(value, Credentials):
            kwargs[name] = value.verify()


def _in_one_thread_call(endpoint: Callable[..., Any]) -> Callable[..., Any]:
    """``endpoint`` (sync), preceded by the verification of its credentials and followed by
    the commit of its session (rolled back when it raises), all in the thread-pool call that
    FastAPI makes for the endpoint: one thread hop per request instead of three."""

    @functools.wraps(endpoint)
    def call(**kwargs: Any) -> Any:
        session = _request_session(kwargs)
        try:
            _verify(kwargs)
            result = endpoint(**kwargs)
        except BaseException:
            if session is not None:
                rollback_session(session)
            raise
        if session is not None:
            commit_session(session)
        return result

    return call


def _verifying(endpoint: Callable[..., Any]) -> Callable[..., Any]:
    """``endpoint`` (async) given its verified principal (looked up in the thread pool)."""

    @functools.wraps(endpoint)
    async def call(**kwargs: Any) -> Any:
        if any(isinstance(v, Credentials) for v in kwargs.values()):
            await run_in_threadpool(_verify, kwargs)
        return await endpoint(**kwargs)

    return call


class TransactionRoute(APIRoute):
    """The route class of every API router: a sync route function runs with its principal
    verified first and its transaction committed after, in the one thread-pool call FastAPI
    makes for it (the session dependency then only closes the session); an async one gets
    its principal verified in the thread pool. Either way the route function receives a
    :class:`Principal`, never unverified :class:`Credentials`.

    The wrapper keeps the function's signature (``functools.wraps``), so FastAPI reads the
    same parameters, dependencies and OpenAPI from it.
    """

    def __init__(self, path: str, endpoint: Callable[..., Any], **kwargs: Any) -> None:
        wrap = _verifying if inspect.iscoroutinefunction(endpoint) else _in_one_thread_call
        super().__init__(path, wrap(endpoint), **kwargs)
