"""Passwords (argon2id), opaque tokens stored as keyed hashes, and the principals of a request."""

from __future__ import annotations

import hashlib
import hmac
import secrets
import uuid
from dataclasses import dataclass, field

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError

_hasher = PasswordHasher()

CLINICIAN_SCOPES = frozenset(
    {"patients:read", "patients:write", "reports:read", "reports:write", "devices:write"}
)
ADMIN_SCOPES = CLINICIAN_SCOPES | {"admin"}
API_KEY_SCOPES = ("patients:read", "reports:read", "patients:write", "reports:write")


def hash_password(password: str) -> str:
    return _hasher.hash(password)


def verify_password(password_hash: str, password: str) -> bool:
    try:
        return _hasher.verify(password_hash, password)
    except (VerificationError, InvalidHashError):
        return False


def new_token(prefix: str) -> str:
    """A high-entropy opaque token (256 bits), e.g. ``tgd_...`` for a device."""
    return f"{prefix}_{secrets.token_urlsafe(32)}"


def token_hash(secret_key: bytes, token: str) -> str:
    """Keyed SHA-256 of a token: what the database stores (a leaked table reveals no token)."""
    return hmac.new(secret_key, token.encode(), hashlib.sha256).hexdigest()


@dataclass(frozen=True)
class Principal:
    """Who makes a request: a clinic user (session token) or an integration (API key)."""

    clinic_id: uuid.UUID
    kind: str  # "user" or "api_key"
    id: uuid.UUID
    scopes: frozenset[str] = field(default_factory=frozenset)

    def has(self, scope: str) -> bool:
        return scope in self.scopes


@dataclass(frozen=True)
class DevicePrincipal:
    """A capture agent authenticated by its device token."""

    device_id: uuid.UUID
    patient_id: uuid.UUID
    clinic_id: uuid.UUID
