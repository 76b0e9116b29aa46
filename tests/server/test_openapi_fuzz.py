"""The OpenAPI is complete and a bounded schemathesis run finds no 500 and no schema violation."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow


def test_every_route_declares_its_error_schema(app):
    spec = app.openapi()
    for path, methods in spec["paths"].items():
        for method, op in methods.items():
            assert op.get("operationId"), (method, path)
            if path == "/healthz":
                continue
            codes = {c for c in op["responses"] if c.startswith("4")}
            assert codes, f"{method} {path} declares no error response"
            for c in codes:
                ref = op["responses"][c]["content"]["application/json"]["schema"]["$ref"]
                assert ref.endswith(("/ErrorBody", "/HTTPValidationError")), (path, c)


def test_schemathesis_finds_no_server_error(app, clinic):
    schemathesis = pytest.importorskip("schemathesis")
    from hypothesis import HealthCheck, given, settings

    schema = schemathesis.openapi.from_asgi("/openapi.json", app)

    failures: list[tuple[str, int, str]] = []

    def fuzz(operation) -> None:
        @settings(max_examples=8, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))  # fmt: skip
        @given(case=operation.as_strategy())
        def run(case):
            response = case.call(headers=clinic.admin)
            try:
                case.validate_response(response)
            except Exception as exc:  # a failed check: 500, undocumented status or schema
                failures.append((operation.label, response.status_code, str(exc)[:300]))

        run()

    for op in schema.get_all_operations():
        fuzz(op.ok())
    assert failures == []
