"""``auv-studio new`` and ``POST /api/missions/build``: the builders from the command line and the API,
with bad numbers named by their option or JSON path."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from missions.builders import CanalSpec, TargetSpec, build_canal, build_target
from missions.schema import load_mission
from server.cli import main


def test_new_canal_writes_a_mission_that_validates_and_runs(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "canal.json"
    args = ["new", "canal", "--centreline", "0,0 150,0 250,60", "--width", "18", "--side", "port",
            "--distance", "3.5", "--current", "0.1,-0.05", "--name", "my canal", "--out", str(out)]
    assert main(args) == 0
    assert "3 waypoints, 2 walls" in capsys.readouterr().err
    made = load_mission(out)
    want = build_canal(CanalSpec(centreline_m=[(0, 0), (150, 0), (250, 60)], width_m=18.0, wall_side="port",
                                 wall_distance_m=3.5, current_mps=(0.1, -0.05), name="my canal"))
    assert made == want
    assert main(["run", str(out), "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["metrics"]["collisions"] == 0


def test_new_canal_takes_the_centreline_as_words_or_one_string(capsys: pytest.CaptureFixture[str]) -> None:
    """``--centreline 0,0 150,0 250,60`` (as the help's ``N,E [N,E ...]`` reads) is the same canal as
    the quoted ``--centreline "0,0 150,0 250,60"``."""
    made = []
    for centreline in (["0,0", "150,0", "250,60"], ["0,0 150,0", "250,60"], ["0,0 150,0 250,60"]):
        assert main(["new", "canal", "--centreline", *centreline, "--width", "18"]) == 0
        made.append(load_mission(capsys.readouterr().out))
    assert made[0] == made[1] == made[2] == build_canal(
        CanalSpec(centreline_m=[(0, 0), (150, 0), (250, 60)], width_m=18.0))


def test_new_target_prints_its_mission(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["new", "target", "--speed", "0.8", "--turn-rate", "-1.5", "--duration", "60"]) == 0
    made = load_mission(capsys.readouterr().out)
    assert made == build_target(TargetSpec(speed_mps=0.8, turn_rate_dps=-1.5, duration_s=60.0))


@pytest.mark.parametrize(("args", "said"), [
    (["canal", "--centreline", "0,0 100,0", "--width", "10", "--distance", "12"],
     "--distance: must be less than width_m (10.0 m)"),
    (["canal", "--centreline", "0,0 0,0 5,5"], "--centreline 1: repeats the point before it"),
    (["target", "--speed", "9"], "--speed: Input should be less than or equal to 5"),
    (["target", "--turn-rate", "nan"], "--turn-rate: Input should be a finite number"),
])
def test_bad_numbers_are_named_by_their_option(args: list[str], said: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["new", *args]) == 2
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err


def test_new_help_shows_the_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["new", "target", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "(default: 8.5)" in out and "deg/s (positive: to starboard) (default: 0.0)" in out


def test_the_api_builds_the_same_missions(client: TestClient) -> None:
    body = {"kind": "canal", "centreline_m": [[0, 0], [120, 30]], "width_m": 30}
    response = client.post("/api/missions/build", json=body)
    assert response.status_code == 200, response.json()
    made = response.json()["mission"]
    assert load_mission(made) == build_canal(CanalSpec(centreline_m=[(0, 0), (120, 30)], width_m=30.0))
    assert client.post("/api/missions/validate", json=made).json()["valid"] is True
    target = client.post("/api/missions/build", json={"kind": "target", "turn_rate_dps": 2}).json()["mission"]
    assert load_mission(target) == build_target(TargetSpec(turn_rate_dps=2.0))
    for bad, path in (
        ({"kind": "canal", "centreline_m": [[0, 0], [1, 1]], "width_m": 1}, "width_m"),
        ({"kind": "canal", "centreline_m": [[0, 0], [0, 0]]}, "centreline_m[1]"),
        ({"kind": "target", "speed_mps": "fast"}, "speed_mps"),
        ({"kind": "target", "name": "a\u0000b"}, "name"),
    ):
        response = client.post("/api/missions/build", json=bad)
        assert response.status_code == 422, response.json()
        assert response.json()["detail"][0]["path"] == path, response.json()
    unknown = client.post("/api/missions/build", json={"kind": "boat"})
    assert unknown.status_code == 422 and "'kind' must be one of 'canal', 'target'" in unknown.text
