"""Clinics, users, login sessions and API keys."""

from __future__ import annotations

import datetime as dt
import uuid

from sqlalchemy import bindparam, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from telegait.server.accounts.models import ApiKey, Clinic, User, UserSession
from telegait.server.core.db import utcnow
from telegait.server.core.errors import Conflict, NotFound, Unauthorized
from telegait.server.core.security import (
    ADMIN_SCOPES,
    CLINICIAN_SCOPES,
    Principal,
    hash_password,
    new_token,
    token_hash,
    verify_password,
)

# verifying against a dummy hash keeps a wrong e-mail as slow as a wrong password
_DUMMY_HASH = hash_password("not-a-password-of-anyone")


def create_clinic(*, session: Session, name: str) -> Clinic:
    clinic = Clinic(name=name)
    session.add(clinic)
    session.flush()
    return clinic


def create_user(
    *, session: Session, clinic_id: uuid.UUID, email: str, name: str, role: str, password: str
) -> User:
    user = User(clinic_id=clinic_id, email=email.lower(), name=name, role=role,
                password_hash=hash_password(password))  # fmt: skip
    try:
        with session.begin_nested():
            session.add(user)
    except IntegrityError:
        raise Conflict(f"a user with e-mail {email} exists") from None
    return user


def login(
    *, session: Session, secret_key: bytes, email: str, password: str, ttl_s: int
) -> tuple[str, dt.datetime]:
    user = session.scalar(select(User).where(User.email == email.lower()))
    if user is None or not user.active:
        verify_password(_DUMMY_HASH, password)
        raise Unauthorized("wrong e-mail or password")
    if not verify_password(user.password_hash, password):
        raise Unauthorized("wrong e-mail or password")
    token = new_token("tgs")
    expires_at = utcnow() + dt.timedelta(seconds=ttl_s)
    session.add(UserSession(user_id=user.id, token_hash=token_hash(secret_key, token),
                            expires_at=expires_at))  # fmt: skip
    session.flush()
    return token, expires_at


def logout(*, session: Session, secret_key: bytes, token: str) -> None:
    row = session.scalar(
        select(UserSession).where(UserSession.token_hash == token_hash(secret_key, token))
    )
    if row is not None and row.revoked_at is None:
        row.revoked_at = utcnow()
        session.flush()


# The two lookups of every request, built once (compiled once, no per-request construction)
# and run on the session's connection: a Core execution, in the request's transaction, without
# the ORM's result handling (a quarter of the lookup's API CPU time, measured).
_SESSION_USER = (
    select(User.clinic_id, User.id, User.role)
    .join(UserSession, UserSession.user_id == User.id)
    .where(UserSession.token_hash == bindparam("token_hash"),
           UserSession.revoked_at.is_(None), UserSession.expires_at > bindparam("now"),
           User.active.is_(True))
)  # fmt: skip
_API_KEY = select(ApiKey.clinic_id, ApiKey.id, ApiKey.scopes).where(
    ApiKey.key_hash == bindparam("key_hash"), ApiKey.revoked_at.is_(None)
)


def principal_for_session(*, session: Session, secret_key: bytes, token: str) -> Principal | None:
    """The user of a live session token: one indexed lookup of its keyed SHA-256 (no argon2)."""
    row = (
        session.connection()
        .execute(_SESSION_USER, {"token_hash": token_hash(secret_key, token), "now": utcnow()})
        .first()
    )
    if row is None:
        return None
    scopes = ADMIN_SCOPES if row.role == "admin" else CLINICIAN_SCOPES
    return Principal(clinic_id=row.clinic_id, kind="user", id=row.id, scopes=scopes)


def principal_for_api_key(*, session: Session, secret_key: bytes, key: str) -> Principal | None:
    """The integration of a live API key: one indexed lookup of its keyed SHA-256."""
    row = session.connection().execute(_API_KEY, {"key_hash": token_hash(secret_key, key)}).first()
    if row is None:
        return None
    return Principal(clinic_id=row.clinic_id, kind="api_key", id=row.id,
                     scopes=frozenset(row.scopes))  # fmt: skip


def get_user(*, session: Session, user_id: uuid.UUID) -> User:
    user = session.get(User, user_id)
    if user is None:
        raise NotFound("no such user")
    return user


def create_api_key(
    *, session: Session, secret_key: bytes, principal: Principal, name: str, scopes: list[str]
) -> tuple[ApiKey, str]:
    key = new_token("tgk")
    api_key = ApiKey(clinic_id=principal.clinic_id, name=name, scopes=sorted(set(scopes)),
                     key_hash=token_hash(secret_key, key), created_by=principal.id)  # fmt: skip
    session.add(api_key)
    session.flush()
    return api_key, key


def list_api_keys(*, session: Session, principal: Principal) -> list[ApiKey]:
    q = select(ApiKey).where(ApiKey.clinic_id == principal.clinic_id).order_by(ApiKey.created_at)
    return list(session.scalars(q))


def revoke_api_key(*, session: Session, principal: Principal, api_key_id: uuid.UUID) -> ApiKey:
    api_key = session.get(ApiKey, api_key_id)
    if api_key is None or api_key.clinic_id != principal.clinic_id:
        raise NotFound("no such API key")
    if api_key.revoked_at is None:
        api_key.revoked_at = utcnow()
        session.flush()
    return api_key
