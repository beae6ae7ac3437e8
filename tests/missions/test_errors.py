"""JSON paths of error locations: union tags are dropped, indices are bracketed."""

from __future__ import annotations

import pytest

from missions.errors import MissionError, format_errors, json_path


@pytest.mark.parametrize(("loc", "path"), [
    ((), ""),
    (("name",), "name"),
    (("environment", "walls", 0, "points_m", 3), "environment.walls[0].points_m[3]"),
    (("environment", "current", "uniform", "velocity_mps", 0), "environment.current.velocity_mps[0]"),
    (("environment", "obstacles", 2, "circle", "radius_m"), "environment.obstacles[2].radius_m"),
    (("task", "target_following", "target", "track", 1, "t_s"), "task.target.track[1].t_s"),
    (("planner", "rules", "inline", "consequents", 0, 4), "planner.rules.consequents[0][4]"),
    (("environment", "current", "grid", "u_north_mps", "3d", 0, 1, 2),
     "environment.current.u_north_mps[0][1][2]"),
    (("grid", "cell_m"), "grid.cell_m"),  # a field named like a tag stays
    (("task", "grid"), "task.grid"),  # not a tag of this union
])
def test_json_path(loc: tuple[str | int, ...], path: str) -> None:
    assert json_path(loc) == path


def test_format_errors() -> None:
    error = MissionError([{"path": "sim.dt_s", "message": "too small"}, {"path": "", "message": "bad"}])
    assert str(error) == "invalid mission:\n  sim.dt_s: too small\n  (document): bad"
    assert format_errors([]) == "invalid mission"
    assert MissionError.at("a", "b").errors == [{"path": "a", "message": "b"}]
