"""The TeleGait processing service: FastAPI app, database, blob store and workers.

Never imported by the core (tests/architecture). Conventions: docs/service.md and
/work/shared/STYLE.md "Service code".
"""
