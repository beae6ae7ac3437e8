"""The committed JSON schema is the one the models generate, and it describes the contract."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from missions import schema
from missions.schema import SCHEMA_PATH, Mission, mission_json_schema


def test_committed_schema_is_current() -> None:
    committed = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    assert committed == mission_json_schema(), "regenerate it: python -m missions.schema"
    assert schema.main(["--check"]) == 0


def test_check_reports_a_stale_schema(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    stale = tmp_path / "mission.schema.json"
    stale.write_text("{}\n", encoding="utf-8")
    monkeypatch.setattr(schema, "SCHEMA_PATH", stale)
    assert schema.main(["--check"]) == 1
    assert schema.main([]) == 0
    assert schema.main(["--check"]) == 0


def test_schema_names_the_contract() -> None:
    generated = Mission.model_json_schema()
    assert generated["additionalProperties"] is False
    assert generated["properties"]["format"]["const"] == "auv-mission/1"
    assert set(generated["required"]) == {"format", "name", "start", "task"}
    assert set(generated["properties"]) >= {"format", "name", "description", "origin", "vehicle", "start",
                                            "sonar", "grid", "environment", "route", "task", "planner", "sim"}
    defs = generated["$defs"]
    assert all(d.get("additionalProperties") is False for d in defs.values() if d.get("type") == "object")
    assert defs["Sonar"]["properties"]["sector_deg"]["exclusiveMinimum"] == 0
    assert defs["Sonar"]["properties"]["sector_deg"]["maximum"] == 360
    assert set(generated["properties"]["task"]["discriminator"]["mapping"]) == {
        "wall_following", "target_following", "waypoints", "coverage"}
