"""One error base class with a status code, one JSON shape ``{"error", "detail"}``.

Routes declare the errors they can answer with ``responses=errors(...)`` so the OpenAPI
(and the generated client) knows every error shape.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from starlette.exceptions import HTTPException as StarletteHTTPException


class ErrorBody(BaseModel):
    """Every error answer of the API."""

    error: str
    detail: Any = None


class AppError(Exception):
    """Base of every error the API answers with; subclasses set ``status_code`` and ``error``."""

    status_code = 400
    error = "bad_request"

    def __init__(self, detail: Any = None, *, headers: dict[str, str] | None = None) -> None:
        super().__init__(detail)
        self.detail = detail
        self.headers = headers


class BadRequest(AppError):
    status_code, error = 400, "bad_request"


class Unauthorized(AppError):
    status_code, error = 401, "unauthorized"


class Forbidden(AppError):
    status_code, error = 403, "forbidden"


class NotFound(AppError):
    status_code, error = 404, "not_found"


class Conflict(AppError):
    status_code, error = 409, "conflict"


class PayloadTooLarge(AppError):
    status_code, error = 413, "payload_too_large"


class UnprocessableContent(AppError):
    """The payload is well-formed but its content is refused (e.g. a corrupt recording part)."""

    status_code, error = 422, "invalid_content"


class TooManyRequests(AppError):
    status_code, error = 429, "too_many_requests"


_DESCRIPTIONS = {
    400: "Bad request",
    401: "Missing or invalid credentials",
    403: "Credentials lack the scope or role",
    404: "Unknown id, or an id of another clinic",
    409: "Conflicts with the current state",
    413: "Body or recording over the size limit",
    415: "Unsupported content type",
    422: "Payload validation failed",
    429: "Rate limit exceeded",
}


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The ``responses=`` entry of a route answering with these error status codes."""
    return {c: {"model": ErrorBody, "description": _DESCRIPTIONS[c]} for c in codes}


def _json(status: int, error: str, detail: Any, headers: dict[str, str] | None = None):
    return JSONResponse(
        status_code=status, content={"error": error, "detail": detail}, headers=headers
    )


def install_handlers(app: FastAPI) -> None:
    """Register the handlers that turn every error into ``{"error", "detail"}``."""

    @app.exception_handler(AppError)
    async def _app_error(_request: Request, exc: AppError) -> JSONResponse:
        return _json(exc.status_code, exc.error, exc.detail, exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        from telegait.server.core.deps import refusal_before_validation

        refused = await refusal_before_validation(request)
        if refused is not None:  # credentials first: 401/403 before 422
            return _json(refused.status_code, refused.error, refused.detail, refused.headers)
        detail = [
            {"loc": list(e.get("loc", ())), "msg": e.get("msg", ""), "type": e.get("type", "")}
            for e in exc.errors()
        ]
        return _json(422, "validation_error", detail)

    @app.exception_handler(StarletteHTTPException)
    async def _http(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
        names = {404: "not_found", 405: "method_not_allowed", 401: "unauthorized"}
        error = names.get(exc.status_code, "http_error")
        return _json(exc.status_code, error, exc.detail, getattr(exc, "headers", None))
