"""``load_mission`` from paths, JSON text and bytes: JSON problems are MissionErrors with a path."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from missions.errors import MissionError
from missions.schema import Mission, load_mission


def _text(doc: dict[str, Any]) -> str:
    return json.dumps(doc)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999", "-1e999"])
def test_non_finite_literals_are_rejected_at_their_path(minimal: dict[str, Any], literal: str) -> None:
    text = _text(minimal).replace('"position_m": [0, 0]', f'"position_m": [0, {literal}]')
    assert literal in text
    with pytest.raises(MissionError) as info:
        load_mission(text)
    assert info.value.errors == [{"path": "start.position_m[1]",
                                  "message": "must be a finite number (NaN and Infinity are not allowed)"}]
    assert "nan" not in str(info.value).lower().replace("nan and", "")


@pytest.mark.parametrize("literal", ["NaN", "Infinity"])
def test_non_finite_literal_deep_in_a_union(minimal: dict[str, Any], literal: str) -> None:
    minimal["environment"] = {"current": {"kind": "time_series", "samples": [
        {"t_s": 0, "velocity_mps": [0.1, 0.0]}, {"t_s": 10, "velocity_mps": [0.1, 12345]}]}}
    text = _text(minimal).replace("12345", literal)
    with pytest.raises(MissionError) as info:
        load_mission(text)
    assert [e["path"] for e in info.value.errors] == ["environment.current.samples[1].velocity_mps[1]"]


@pytest.mark.parametrize(("text", "message"), [
    ("{", "invalid JSON at line 1 column 2"),
    ('{"format": "auv-mission/1",}', "invalid JSON"),
    ("", "invalid JSON"),
    ('{"name": "a", "name": "b"}', "duplicate key 'name'"),
    ("[" * 100_000 + "]" * 100_000, "invalid JSON"),
    ("[1, 2]", "must be a JSON object"),
])
def test_bad_json_text_is_a_mission_error(text: str, message: str) -> None:
    with pytest.raises(MissionError) as info:
        load_mission(text)
    assert len(info.value.errors) == 1
    assert info.value.errors[0]["path"] == ""
    assert message in info.value.errors[0]["message"]


def test_bytes_must_be_utf8() -> None:
    with pytest.raises(MissionError, match="not UTF-8"):
        load_mission(b'{"name": "\xff"}')


@pytest.mark.parametrize("as_type", [str, Path, bytes, "text", "dict"])
def test_sources(minimal: dict[str, Any], tmp_path: Path, as_type: Any) -> None:
    path = tmp_path / "mission.json"
    path.write_text(_text(minimal), encoding="utf-8")
    source: Any
    if as_type is bytes:
        source = path.read_bytes()
    elif as_type == "text":
        source = path.read_text(encoding="utf-8")
    elif as_type == "dict":
        source = minimal
    else:
        source = as_type(path)
    assert isinstance(load_mission(source), Mission)


@pytest.mark.parametrize("name", ["missing.json", "no/such/dir/mission.json"])
def test_missing_file(tmp_path: Path, name: str) -> None:
    with pytest.raises(MissionError, match="cannot read mission file"):
        load_mission(str(tmp_path / name))


def test_unsupported_source_type() -> None:
    with pytest.raises(MissionError, match="cannot load a mission from a int"):
        load_mission(42)
