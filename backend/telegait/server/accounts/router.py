from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Header, status

from telegait.server.accounts import service as accounts_service
from telegait.server.accounts.schemas import (
    ApiKeyCreated,
    ApiKeyIn,
    ApiKeyOut,
    LoginIn,
    TokenOut,
    UserIn,
    UserOut,
)
from telegait.server.core.deps import Admin, AnyPrincipal, Ctx, DbSession, TransactionRoute
from telegait.server.core.errors import Forbidden, errors

router = APIRouter(prefix="/api/v1", tags=["accounts"], route_class=TransactionRoute)


@router.post("/auth/login", operation_id="auth_login", response_model=TokenOut,
             responses=errors(401, 413, 422))  # fmt: skip
def login(body: LoginIn, session: DbSession, ctx: Ctx) -> TokenOut:
    """Exchange e-mail and password for a short-lived bearer token."""
    token, expires_at = accounts_service.login(
        session=session, secret_key=ctx.config.secret_key, email=body.email,
        password=body.password, ttl_s=ctx.config.settings.session_ttl_s,
    )  # fmt: skip
    return TokenOut(access_token=token, expires_at=expires_at)


@router.post("/auth/logout", operation_id="auth_logout", status_code=status.HTTP_204_NO_CONTENT,
             responses=errors(401))  # fmt: skip
def logout(
    principal: AnyPrincipal,
    session: DbSession,
    ctx: Ctx,
    authorization: Annotated[str | None, Header(include_in_schema=False)] = None,
) -> None:
    """Revoke the bearer token of this request."""
    if principal.kind == "user" and authorization:
        accounts_service.logout(
            session=session, secret_key=ctx.config.secret_key, token=authorization[7:].strip()
        )


@router.get("/auth/me", operation_id="auth_me", response_model=UserOut, responses=errors(401, 403))
def me(principal: AnyPrincipal, session: DbSession) -> UserOut:
    """The logged-in user."""
    if principal.kind != "user":
        raise Forbidden("an API key is not a user")
    return UserOut.model_validate(accounts_service.get_user(session=session, user_id=principal.id))


@router.post("/users", operation_id="users_create", response_model=UserOut, status_code=201,
             responses=errors(401, 403, 409, 413, 422))  # fmt: skip
def create_user(body: UserIn, principal: Admin, session: DbSession) -> UserOut:
    """Add a clinician or an admin to the caller's clinic (admins only)."""
    user = accounts_service.create_user(
        session=session, clinic_id=principal.clinic_id, email=body.email, name=body.name,
        role=body.role, password=body.password,
    )  # fmt: skip
    return UserOut.model_validate(user)


@router.post("/api-keys", operation_id="api_keys_create", response_model=ApiKeyCreated,
             status_code=201, responses=errors(401, 403, 413, 422))  # fmt: skip
def create_api_key(body: ApiKeyIn, principal: Admin, session: DbSession, ctx: Ctx) -> ApiKeyCreated:
    """Create an integration API key with scopes; the key is shown once."""
    api_key, key = accounts_service.create_api_key(
        session=session, secret_key=ctx.config.secret_key, principal=principal, name=body.name,
        scopes=list(body.scopes),
    )  # fmt: skip
    return ApiKeyCreated(**ApiKeyOut.model_validate(api_key).model_dump(), key=key)


@router.get("/api-keys", operation_id="api_keys_list", response_model=list[ApiKeyOut],
            responses=errors(401, 403))  # fmt: skip
def list_api_keys(principal: Admin, session: DbSession) -> list[ApiKeyOut]:
    """The clinic's API keys (without the keys)."""
    keys = accounts_service.list_api_keys(session=session, principal=principal)
    return [ApiKeyOut.model_validate(k) for k in keys]


@router.post("/api-keys/{api_key_id}/revoke", operation_id="api_keys_revoke",
             response_model=ApiKeyOut, responses=errors(401, 403, 404, 422))  # fmt: skip
def revoke_api_key(api_key_id: uuid.UUID, principal: Admin, session: DbSession) -> ApiKeyOut:
    """Revoke an API key: it stops working at once."""
    return ApiKeyOut.model_validate(
        accounts_service.revoke_api_key(session=session, principal=principal, api_key_id=api_key_id)
    )
