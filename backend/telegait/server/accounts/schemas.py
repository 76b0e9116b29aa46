from __future__ import annotations

import datetime as dt
import uuid
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, GetJsonSchemaHandler, model_validator
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema

from telegait.server.core.security import API_KEY_SCOPES

NO_NUL_PATTERN = r"^[^\x00]*$"
# Whitespace and control characters spelled out: Python's, pydantic-core's (Rust) and
# ECMAScript's ``\s`` disagree on U+0085 and U+FEFF, so ``\s`` alone lets a client that
# checks the OpenAPI pattern send an address the server refuses.
_NOT_IN_EMAIL = r"@\s\x00-\x1f\x7f-\x9f\u2028\u2029\ufeff"
EMAIL_PATTERN = rf"^[^{_NOT_IN_EMAIL}]+@[^{_NOT_IN_EMAIL}]+$"


def _has_nul(value: Any) -> bool:
    if isinstance(value, str):
        return "\x00" in value
    if isinstance(value, dict):
        return any(_has_nul(k) or _has_nul(v) for k, v in value.items())
    if isinstance(value, list | tuple):
        return any(_has_nul(v) for v in value)
    return False


class Strict(BaseModel):
    """Request bodies refuse unknown fields and text with NUL characters (422): no database
    stores NUL in text (PostgreSQL refuses it)."""

    model_config = ConfigDict(extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _no_nul(cls, data: Any) -> Any:
        if _has_nul(data):
            raise ValueError("text must not contain NUL (\\u0000) characters")
        return data

    @classmethod
    def __get_pydantic_json_schema__(
        cls, core_schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        """The OpenAPI says so: every text field without a pattern gets ``NO_NUL_PATTERN``."""
        schema = handler.resolve_ref_schema(handler(core_schema))
        for prop in schema.get("properties", {}).values():
            for alternative in prop.get("anyOf", [prop]):
                if alternative.get("type") == "string" and "pattern" not in alternative:
                    alternative["pattern"] = NO_NUL_PATTERN
        return schema


class LoginIn(Strict):
    email: str = Field(min_length=3, max_length=320)
    password: str = Field(min_length=1, max_length=1000)


class TokenOut(BaseModel):
    access_token: str
    token_type: Literal["bearer"] = "bearer"
    expires_at: dt.datetime


class UserOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID
    clinic_id: uuid.UUID
    email: str
    name: str
    role: Literal["clinician", "admin"]


class UserIn(Strict):
    email: str = Field(min_length=3, max_length=320, pattern=EMAIL_PATTERN)
    name: str = Field(min_length=1, max_length=200)
    role: Literal["clinician", "admin"] = "clinician"
    password: str = Field(min_length=10, max_length=1000)


ApiScope = Literal[API_KEY_SCOPES]  # type: ignore[valid-type]


class ApiKeyIn(Strict):
    name: str = Field(min_length=1, max_length=200)
    scopes: list[ApiScope] = Field(min_length=1, max_length=len(API_KEY_SCOPES))


class ApiKeyOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID
    name: str
    scopes: list[str]
    created_at: dt.datetime
    revoked_at: dt.datetime | None


class ApiKeyCreated(ApiKeyOut):
    key: str = Field(description="Shown once; the server keeps only its hash")
