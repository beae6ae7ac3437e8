"""Schemathesis over the service's own OpenAPI document: whatever a client sends, no 5xx, and every
response matches the documented status codes, content types, headers and schemas.

Work submitted here is taken by an executor that never starts it, so the run exercises the API layer
(validation, store, queue limits) without flying generated missions.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis import checks
from schemathesis.python.asgi import shutdown_lifespans

from server.api.app import create_app
from server.settings import Settings
from tests.server.api_helpers import IdleExecutor

_DATA = Path(tempfile.mkdtemp(prefix="auv-studio-schemathesis-"))
app = create_app(Settings(data_dir=_DATA, max_active=8, allowed_hosts=("testserver",)),
                 executor=IdleExecutor())
schema = schemathesis.openapi.from_asgi("/openapi.json", app)

CHECKS = [
    checks.not_a_server_error,
    checks.status_code_conformance,
    checks.content_type_conformance,
    checks.response_headers_conformance,
    checks.response_schema_conformance,
]


@pytest.fixture(scope="module", autouse=True)
def _stop_the_app() -> Iterator[None]:
    yield
    shutdown_lifespans()
    shutil.rmtree(_DATA, ignore_errors=True)


@pytest.mark.slow
@schema.parametrize()
@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)
def test_the_api_keeps_its_contract(case: schemathesis.Case) -> None:
    case.call_and_validate(checks=CHECKS)
