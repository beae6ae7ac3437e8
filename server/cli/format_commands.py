"""``auv-studio import``, ``export``, ``import-current`` and ``new``: missions in and out of other tools'
files, and built from a few numbers.

These load no simulator: :mod:`missions.formats` and the geodetic libraries only.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime
from pathlib import Path

from missions.errors import MissionError
from missions.formats import export_mission, import_mission
from missions.formats.registry import MAX_IMPORT_BYTES, format_of_filename
from missions.geodetic import parse_origin
from missions.schema import Mission, load_mission

__all__ = ["dispatch_format_command"]

EXIT_OK, EXIT_USAGE = 0, 2


def _fail(message: str) -> int:
    sys.stderr.write(f"auv-studio: {message}\n")
    return EXIT_USAGE


def _warn(warnings: tuple[str, ...]) -> None:
    for warning in warnings:
        sys.stderr.write(f"auv-studio: warning: {warning}\n")


def _read_bytes(path: Path, limit: int) -> bytes:
    try:
        size = path.stat().st_size
        if size > limit:
            raise MissionError.at(
                "", f"{path} is {size / 2**20:.1f} MB; at most {limit // 2**20} MB are read"
            )
        return path.read_bytes()
    except OSError as exc:
        raise MissionError.at("", f"cannot read {str(path)[:200]}: {exc.strerror}") from None


def _write(path: Path | None, text: str) -> None:
    if path is None:
        sys.stdout.write(text)
        return
    try:
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)  # never a half-written file under the name asked for
    except OSError as exc:
        raise MissionError.at("", f"--out: cannot write {str(path)[:200]}: {exc.strerror}") from None


def _mission_json(mission: Mission) -> str:
    return json.dumps(mission.model_dump(mode="json", exclude_unset=True), indent=2, allow_nan=False) + "\n"


def _import(args: argparse.Namespace) -> int:
    format_name = args.format or format_of_filename(args.file.name)
    if format_name is None:
        return _fail(f"cannot tell the format of {args.file.name!r} from its suffix: give --format")
    try:
        origin = parse_origin(args.origin) if args.origin else None
    except ValueError as exc:
        return _fail(f"--origin: {exc}")
    base = load_mission(args.into) if args.into is not None else None
    data = _read_bytes(args.file, MAX_IMPORT_BYTES)
    imported = import_mission(data, format_name, origin=origin, base=base, name=args.name or args.file.stem)
    if args.name:
        imported = type(imported)(imported.mission.model_copy(update={"name": args.name}), imported.warnings)
    _warn(imported.warnings)
    _write(args.out, _mission_json(imported.mission))
    route = imported.mission.route.waypoints_m or []
    sys.stderr.write(
        f"auv-studio: {args.file.name} ({format_name}) -> {args.out}: {len(route)} waypoints, "
        f"{len(imported.mission.environment.obstacles)} obstacles, "
        f"{len(imported.mission.environment.walls)} walls\n"
    )
    return EXIT_OK


def _export(args: argparse.Namespace) -> int:
    mission = load_mission(Path(args.mission))
    exported = export_mission(mission, args.format)
    _warn(exported.warnings)
    _write(args.out, exported.text)
    return EXIT_OK


def _import_current(args: argparse.Namespace) -> int:
    start = None
    if args.start_time:
        try:
            start = datetime.fromisoformat(args.start_time)
        except ValueError:
            return _fail(
                f"--start-time must be an ISO 8601 time such as 2026-12-01T06:00:00Z, "
                f"got {args.start_time[:60]!r}"
            )
    from missions.formats.netcdf_current import MAX_NETCDF_BYTES, current_from_netcdf  # scipy, xarray: 1 s

    mission = load_mission(args.mission)
    data = _read_bytes(args.netcdf, MAX_NETCDF_BYTES)
    imported = current_from_netcdf(data, mission, start=start, source_name=args.netcdf.name)
    _warn(imported.warnings)
    _write(args.out, _mission_json(imported.mission))
    return EXIT_OK


# the builder specs' fields as the options that set them
NEW_OPTIONS = {"centreline_m": "--centreline", "width_m": "--width", "wall_side": "--side",
               "wall_distance_m": "--distance", "cruise_speed_mps": "--speed", "speed_mps": "--speed",
               "turn_rate_dps": "--turn-rate", "weave_period_s": "--weave-period", "duration_s": "--duration",
               "heading_deg": "--heading", "start_distance_m": "--start-distance",
               "follow_distance_m": "--follow-distance", "current_mps": "--current", "name": "--name"}


def _new(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from missions.builders import CanalSpec, TargetSpec, build_canal, build_target

    given: dict[str, object] = {"name": args.name} if args.name else {}
    if args.current is not None:
        given["current_mps"] = args.current[0] if len(args.current) == 1 else args.current
    try:
        if args.builder == "canal":
            centreline = [point for words in args.centreline for point in words]  # "0,0 9,0" or 0,0 9,0
            mission = build_canal(CanalSpec(centreline_m=centreline, width_m=args.width,
                                            wall_side=args.side, wall_distance_m=args.distance,
                                            cruise_speed_mps=args.speed, **given))  # type: ignore[arg-type]
        else:
            mission = build_target(TargetSpec(
                speed_mps=args.speed, turn_rate_dps=args.turn_rate, weave_period_s=args.weave_period,
                duration_s=args.duration, heading_deg=args.heading, start_distance_m=args.start_distance,
                follow_distance_m=args.follow_distance, **given))  # type: ignore[arg-type]
    except ValidationError as exc:
        lines = []
        for error in exc.errors():
            field = str(error["loc"][0]) if error["loc"] else ""
            where = ".".join(str(k) for k in error["loc"][1:])
            lines.append(f"{NEW_OPTIONS.get(field, field)}{' ' + where if where else ''}: {error['msg']}")
        return _fail(f"cannot make a {args.builder} mission:\n  " + "\n  ".join(lines))
    _write(args.out, _mission_json(mission))
    route = mission.route.waypoints_m or []
    sys.stderr.write(f"auv-studio: {args.builder} mission {mission.name!r} -> {args.out or 'stdout'}: "
                     f"{len(route)} waypoints, {len(mission.environment.walls)} walls, "
                     f"{mission.sim.max_time_s:g} s; edit it, then run it\n")
    return EXIT_OK


def dispatch_format_command(args: argparse.Namespace) -> int:
    """Run ``import``, ``export``, ``import-current`` or ``new``; bad input is a message and exit code 2."""
    commands = {"import": _import, "export": _export, "import-current": _import_current, "new": _new}
    try:
        return commands[args.command](args)
    except MissionError as exc:
        if args.command in ("export", "new"):
            return _fail(str(exc))
        source = args.file if args.command == "import" else args.netcdf
        lines = [f"{e['path'] or '(file)'}: {e['message']}" for e in exc.errors]
        return _fail(f"cannot import {source.name}:\n  " + "\n  ".join(lines))
