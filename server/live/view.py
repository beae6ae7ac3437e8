"""The live 3-D view: one viser scene on loopback, reached by browsers only through the app.

Shows a mission (walls, obstacles, route and waypoints, start, current arrows, the target's track),
lets the user edit it in 3-D (drag waypoints, obstacle centres and wall points; click the sea surface
to add a waypoint or an obstacle; click one to delete it) into a *draft* the page reads back, and
plays finished runs at 1x, 10x or as fast as frames go: the vehicle (a torpedo mesh) with its sonar
fan and beam, raw pings, the evidential grid as tiles coloured by belief (unknown apart), the trail in
chunks, the target with the tracker's estimate and uncertainty circle, moving obstacles moving.
Compare mode overlays several runs' trajectories. This is the only module that imports viser.

Updates go out once per tick (20 Hz) inside ``server.atomic()``; only grid tiles whose cells changed
are re-sent; the trail grows in chunks of ``TRAIL_CHUNK`` samples.
"""

from __future__ import annotations

import asyncio
import contextlib
import copy
import io
import logging
import math
import secrets
import threading
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Literal

import numpy as np
import viser
from numpy.typing import NDArray

from missions.geodetic import GeoFrame
from missions.schema import Mission, Origin
from missions.trajectory_export import TRAJECTORY_COLUMNS
from planner.current import sample_current_batch
from planner.scenario import Scenario
from planner.state import P_T
from planner.tasks import TargetFollowingTask
from server.flight import compile_flight
from server.live.geometry import (
    TILE_CELLS,
    circle_points,
    enu,
    fan_mesh,
    grid_tile_rgba,
    ping_colours,
    ping_returns,
    polyline_segments,
    torpedo_mesh,
    view_aids,
    yaw_quaternion,
)
from server.live.replay import GridPlayer, Replay
from server.live.runs import LiveGrid, LiveSource

__all__ = ["LiveView", "LiveSession", "EditMode", "CameraView", "TICK_S", "MAX_SPEED", "speed_value",
           "VISER_PAGE", "DEFAULT_SESSION", "MAX_SESSIONS", "SESSION_ID_PATTERN", "mission_bounds_m"]

log = logging.getLogger("auv_studio.live")

EditMode = Literal["view", "add_waypoint", "add_obstacle", "delete", "edit_walls"]
CameraView = Literal["top", "orbit"]
VISER_PAGE = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"
"""viser's browser client (one self-contained page); the app serves it at ``/viser/``."""
TICK_S = 0.05
DEFAULT_SESSION = "default"  # the scene of API calls that name no session
MAX_SESSIONS = 32  # viewers' sessions kept at once (the least recently used one without a tab goes)
SESSION_ID_PATTERN = r"^[A-Za-z0-9_-]{1,40}$"
TOP_DOWN_HEIGHT_PER_M = 1.1  # camera height per metre of the mission's extent, looking down
ORBIT_TILT_RAD = math.radians(50.0)  # the orbit view: looking this far down from the horizon
GRID_LEGEND = "evidential grid: red occupied, blue empty, grey unknown"
MAX_SPEED = 200.0  # "as fast as it goes": 10 s of mission per 50 ms frame
TRAIL_CHUNK = 200
CURRENT_EVERY_S = 2.0
PINGS_SHOWN = 400
COMPARE_COLOURS = [
    (255, 140, 0),
    (0, 170, 255),
    (60, 200, 90),
    (230, 60, 200),
    (240, 220, 40),
    (150, 150, 255),
]
_COL = {name: k for k, name in enumerate(TRAJECTORY_COLUMNS)}


@dataclass
class _Playback:
    run_id: str
    table: NDArray[np.float64]
    replay: Replay | LiveSource
    scenario: Scenario
    grid: GridPlayer | LiveGrid
    t_s: float = 0.0
    speed: float = 1.0
    playing: bool = True
    nodes: dict[str, Any] = field(default_factory=dict)
    trail: list[Any] = field(default_factory=list)
    trail_rows: int = 0
    pings_shown: int = -1
    frames_sent: int = 0
    mission: Mission | None = None
    current_scale: float | None = None
    current_bucket: int = 0
    live: LiveSource | None = None  # a live run's (server.live.runs), else None
    revision: int = 0  # of the live run's mission (a change makes a new one)

    @property
    def duration_s(self) -> float:
        """A replay's length; a live run's time flown so far."""
        if self.live is not None:
            return self.live.t_s
        return float(self.table[-1, _COL["t_s"]])


class LiveSession:
    """One viewer's scene: its mission and draft, its edit mode, the run it plays or the runs it
    compares, drawn into the viser client bound to it (a browser tab's view; none until one
    connects). Every method takes the session's lock: the API's threads, viser's and the tick
    thread all call in."""

    def __init__(self, session_id: str) -> None:
        self.id = session_id
        self.client: viser.ClientHandle | None = None
        self.used_s = time.monotonic()
        self._lock = threading.RLock()
        self._draft: dict[str, Any] | None = None
        self._draft_revision = 0
        self._edited_in_3d = False
        self._mode: str = "view"
        self._playback: _Playback | None = None
        self._compare: list[str] = []
        self._compare_scene: tuple[Mission, list[tuple[str, str, NDArray[np.float64]]]] | None = None
        self._handles: list[Any] = []
        self._origin: Origin | None = None  # of the mission shown: the cursor's lat/lon
        self.follow = False  # the camera follows the vehicle of the run shown
        self.view: CameraView = "top"
        self._shown: Mission | None = None

    # ---- what the API reads -----------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        with self._lock:
            p = self._playback
            return {
                "id": self.id,
                "mode": self._mode,
                "mission_name": None if self._draft is None else self._draft.get("name"),
                "draft_revision": self._draft_revision,
                "run_id": None if p is None else p.run_id,
                "t_s": None if p is None else round(p.t_s, 3),
                "duration_s": None if p is None else p.duration_s,
                "playing": False if p is None else p.playing,
                "speed": None if p is None else ("max" if p.speed >= MAX_SPEED else p.speed),
                "frames_sent": 0 if p is None else p.frames_sent,
                "compare_run_ids": list(self._compare),
                "live": p is not None and p.live is not None,
                "view": self.view,
                "follow": self.follow,
                "clients": 0 if self.client is None else 1,
            }

    def draft(self) -> tuple[int, dict[str, Any] | None, bool]:
        """Revision, document and whether the last change was made in 3-D (not by ``show_mission``)."""
        with self._lock:
            return self._draft_revision, copy.deepcopy(self._draft), self._edited_in_3d

    # ---- showing and editing a mission ------------------------------------------------------------
    def show_mission(self, document: dict[str, Any]) -> int:
        """Show ``document`` (a valid mission) for editing; stops any playback. The new draft revision."""
        with self._lock:
            self._playback = None
            self._compare = []
            self._draft = copy.deepcopy(document)
            self._draft_revision += 1
            self._edited_in_3d = False
            self._draw_mission(Mission.model_validate(document), editable=True)
            return self._draft_revision

    def set_mode(self, mode: EditMode) -> None:
        with self._lock:
            self._mode = mode
            if self._draft is not None and self._playback is None and not self._compare:
                self._draw_mission(Mission.model_validate(self._draft), editable=True)

    def _edited(self) -> None:
        """The draft changed in 3-D: bump its revision and redraw what depends on it."""
        assert self._draft is not None
        self._draft_revision += 1
        self._edited_in_3d = True
        try:
            mission = Mission.model_validate(self._draft)
        except ValueError:  # an edit left it invalid (e.g. too few waypoints): the page shows why
            return
        self._draw_mission(mission, editable=True, handles=False)

    def _on_scene_click(self, event: Any) -> None:
        origin, direction = np.asarray(event.ray_origin), np.asarray(event.ray_direction)
        if abs(direction[2]) < 1e-9:
            return
        s = -origin[2] / direction[2]
        if s <= 0:
            return
        hit = origin + s * direction
        north, east = float(hit[1]), float(hit[0])
        with self._lock:
            if self._mode == "view" or self._playback is not None or self._compare_scene is not None:
                self._show_position(north, east)  # the clicked point's coordinates, local and on the globe
                return
            if self._draft is None:
                return
            if self._mode == "add_waypoint":
                route = self._draft.setdefault("route", {})
                waypoints = route.get("waypoints_m") or []
                waypoints.append([round(north, 2), round(east, 2)])
                route["waypoints_m"] = waypoints
            elif self._mode == "add_obstacle":
                environment = self._draft.setdefault("environment", {})
                environment.setdefault("obstacles", []).append(
                    {"shape": "circle", "center_m": [round(north, 2), round(east, 2)], "radius_m": 2.0}
                )
            else:
                return
            self._edited()
            self._draw_mission(Mission.model_validate(self._draft), editable=True)

    def _show_position(self, north_m: float, east_m: float) -> None:
        if self.client is None:
            return
        text = f"N {north_m:.1f} m, E {east_m:.1f} m"
        if self._origin is not None:
            lat, lon = GeoFrame.from_origin(self._origin).point_to_geodetic((north_m, east_m))
            text += f"  ({lat:.6f}, {lon:.6f})"
        self.client.scene.add_label("/view/cursor", text, position=enu((north_m, east_m), -0.5),
                                    anchor="bottom-left")
        self.client.scene.add_icosphere("/view/cursor_mark", radius=0.5, color=(0, 0, 0),
                                        position=enu((north_m, east_m), -0.1))

    def _move_waypoint(self, index: int, position: NDArray[np.float64]) -> None:
        with self._lock:
            if self._draft is None:
                return
            waypoints = self._draft["route"]["waypoints_m"]
            waypoints[index] = [round(float(position[1]), 2), round(float(position[0]), 2)]
            self._edited()

    def _move_obstacle(self, index: int, position: NDArray[np.float64]) -> None:
        with self._lock:
            if self._draft is None:
                return
            obstacle = self._draft["environment"]["obstacles"][index]
            obstacle["center_m"] = [round(float(position[1]), 2), round(float(position[0]), 2)]
            self._edited()

    def _move_wall_point(self, wall: int, point: int, position: NDArray[np.float64]) -> None:
        with self._lock:
            if self._draft is None:
                return
            self._draft["environment"]["walls"][wall]["points_m"][point] = [
                round(float(position[1]), 2),
                round(float(position[0]), 2),
            ]
            self._edited()

    def _dragged(self, what: tuple[Any, ...], control: Any, event: object) -> None:
        """A gizmo moved: take its position when the drag ends (not on every step of it)."""
        if getattr(event, "phase", "end") != "end":
            return
        position = np.asarray(control.position, dtype=np.float64)
        if what[0] == "waypoint":
            self._move_waypoint(what[1], position)
        elif what[0] == "obstacle":
            self._move_obstacle(what[1], position)
        else:
            self._move_wall_point(what[1], what[2], position)

    def _clicked(self, kind: str, index: int, _event: object) -> None:
        self._delete(kind, index)

    def _delete(self, kind: str, index: int) -> None:
        with self._lock:
            if self._draft is None or self._mode != "delete":
                return
            if kind == "waypoint":
                waypoints = self._draft["route"]["waypoints_m"]
                if len(waypoints) <= 1:
                    return
                del waypoints[index]
            else:
                del self._draft["environment"]["obstacles"][index]
            self._edited()
            self._draw_mission(Mission.model_validate(self._draft), editable=True)

    # ---- drawing ----------------------------------------------------------------------------------
    def _draw_mission(
        self, mission: Mission, *, editable: bool, handles: bool = True, moving: bool = True
    ) -> None:
        """Draw the mission; ``moving=False`` leaves moving obstacles to the run being played."""
        self._origin = mission.origin
        self._shown = mission
        client = self.client
        if client is None:
            return
        scene = client.scene
        with client.atomic():
            if handles:
                for handle in self._handles:
                    handle.remove()
                self._handles = []
                scene.reset()
                scene.set_up_direction("+z")
            env = mission.environment
            for w, wall in enumerate(env.walls):
                scene.add_line_segments(
                    f"/mission/walls/{w}", polyline_segments(wall.points_m), (90, 90, 90), thickness=0.6
                )
            moved = {c.index for c in env.changes if c.kind == "move_obstacle"}
            for o, obstacle in enumerate(env.obstacles):
                if (
                    obstacle.shape == "circle"
                    and not moving
                    and (o in moved or (obstacle.velocity_mps is not None
                                        and any(v != 0.0 for v in obstacle.velocity_mps)))
                ):
                    continue  # the run being played draws it where it is at its time
                if obstacle.shape == "circle":
                    ring = circle_points((0.0, 0.0), obstacle.radius_m)
                    scene.add_line_segments(
                        f"/mission/obstacles/{o}",
                        polyline_segments(ring),
                        (40, 40, 40),
                        thickness=0.4,
                        position=enu(obstacle.center_m),
                    )
                else:
                    closed = [*obstacle.points_m, obstacle.points_m[0]]
                    scene.add_line_segments(
                        f"/mission/obstacles/{o}", polyline_segments(closed), (40, 40, 40), thickness=0.4
                    )
            waypoints = mission.route.waypoints_m or []
            if len(waypoints) >= 2:
                scene.add_line_segments(
                    "/mission/route", polyline_segments(waypoints, -0.05), (20, 120, 220), thickness=0.3
                )
            for k, point in enumerate(waypoints):
                sphere = scene.add_icosphere(
                    f"/mission/waypoints/{k}", radius=1.2, color=(20, 120, 220), position=enu(point)
                )
                if editable and handles:
                    sphere.on_click(partial(self._clicked, "waypoint", k))
                scene.add_label(f"/mission/waypoint_labels/{k}", f"WP {k}", position=enu(point, -1.5),
                                anchor="bottom-center")
            scene.add_icosphere(
                "/mission/start",
                radius=1.0,
                color=(40, 180, 40),
                position=enu(mission.start.position_m),
            )
            target = getattr(mission.task, "target", None)
            if target is not None and len(target.track) >= 2:
                track = [sample.position_m for sample in target.track]
                scene.add_line_segments(
                    "/mission/target_track", polyline_segments(track, -0.02), (230, 120, 0), thickness=0.15
                )
            self._draw_current(mission)
            self._draw_view_aids(mission)
            if editable and handles:
                self._add_edit_handles(mission)
            if handles:
                self._set_camera(mission)

    def _draw_view_aids(self, mission: Mission) -> None:
        """A metre grid, a scale bar, a north arrow and the grid's colour legend (scene labels keep
        their size on screen at any zoom)."""
        assert self.client is not None
        scene = self.client.scene
        aids = view_aids(*mission_bounds_m(mission))
        scene.add_grid("/view/grid", aids.grid_size_m, aids.grid_size_m, plane="xy",
                       cell_size=aids.grid_cell_m, section_size=aids.grid_section_m,
                       cell_color=(215, 222, 230), section_color=(160, 175, 190),
                       fade_distance=4.0 * aids.grid_size_m, position=enu(aids.grid_centre_ne_m, 0.4))
        scene.add_line_segments("/view/scale_bar", aids.scale_segments, (20, 20, 20), thickness=0.5)
        scene.add_label("/view/scale_label", f"{aids.scale_m:g} m (grid {aids.grid_cell_m:g} m)",
                        position=enu(aids.scale_label_ne_m), anchor="top-center")
        scene.add_line_segments("/view/north_arrow", aids.north_segments, (200, 30, 30), thickness=0.6)
        scene.add_label("/view/north_label", "N", position=enu(aids.north_label_ne_m), anchor="bottom-center")
        legend_ne = (aids.scale_label_ne_m[0], aids.scale_label_ne_m[1] + 2.0 * aids.scale_m)
        scene.add_label("/view/legend", GRID_LEGEND, position=enu(legend_ne), anchor="top-left")

    def _add_edit_handles(self, mission: Mission) -> None:
        assert self.client is not None
        for k, point in enumerate(mission.route.waypoints_m or []):
            self._add_gizmo(f"/edit/waypoint_{k}", 4.0, point, ("waypoint", k))
        for o, obstacle in enumerate(mission.environment.obstacles):
            if obstacle.shape != "circle":
                continue
            self._add_gizmo(f"/edit/obstacle_{o}", 3.0, obstacle.center_m, ("obstacle", o))
            pick = self.client.scene.add_icosphere(
                f"/edit/obstacle_pick_{o}", radius=0.8, color=(40, 40, 40), position=enu(obstacle.center_m)
            )
            pick.on_click(partial(self._clicked, "obstacle", o))
            self._handles.append(pick)
        if self._mode == "edit_walls":
            for w, wall in enumerate(mission.environment.walls):
                for p, point in enumerate(wall.points_m):
                    self._add_gizmo(f"/edit/wall_{w}_{p}", 2.5, point, ("wall", w, p))

    def _add_gizmo(self, name: str, scale: float, point_ne_m: Any, what: tuple[Any, ...]) -> None:
        """A gizmo that slides ``what`` over the sea surface (x/y only, no rotation)."""
        assert self.client is not None
        control = self.client.scene.add_transform_controls(
            name,
            scale=scale,
            position=enu(point_ne_m),
            active_axes=(True, True, False),
            disable_rotations=True,
            depth_test=False,
        )
        control.on_update(partial(self._dragged, what, control))
        self._handles.append(control)

    def _draw_current(
        self, mission: Mission, t_s: float = 0.0, scenario: Scenario | None = None, scale: float | None = None
    ) -> float | None:
        """Arrows of the current on a 7 x 7 lattice at ``t_s``; returns the metres-per-(m/s) scale used
        (pass it back to keep arrow lengths comparable over a replay)."""
        assert self.client is not None
        if scenario is None:
            try:
                scenario = compile_flight(mission)
            except ValueError:
                return None
        points = np.vstack(
            [
                scenario.world.static_points_m(),
                np.asarray(mission.start.position_m, dtype=np.float64)[None, :],
            ]
        )
        lo, hi = points.min(axis=0), points.max(axis=0)
        n_grid = np.linspace(lo[0], hi[0], 7)
        e_grid = np.linspace(lo[1], hi[1], 7)
        lattice = np.array([(n, e) for n in n_grid for e in e_grid])
        velocity = sample_current_batch(scenario.current, t_s, lattice)
        speed = np.hypot(velocity[:, 0], velocity[:, 1])
        if scale is None:
            if not np.any(speed > 1e-3):
                return None
            scale = 0.6 * max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), 10.0) / 7.0 / float(speed.max())
        tips = lattice + scale * velocity
        segments = np.stack([enu(lattice, -0.1), enu(tips, -0.1)], axis=1)
        self.client.scene.add_line_segments("/mission/current", segments, (0, 150, 150), thickness=0.25)
        return scale

    def _set_camera(self, mission: Mission, around_start_m: float | None = None) -> None:
        """Frame the whole mission from above (north up), or ``around_start_m`` metres around the
        start (to watch a run)."""
        if self.client is None:
            return
        lo, hi = mission_bounds_m(mission)
        centre = 0.5 * (lo + hi)
        extent = float(max(hi[0] - lo[0], hi[1] - lo[1], 20.0))
        if around_start_m is not None:
            centre, extent = np.asarray(mission.start.position_m, dtype=np.float64), around_start_m
        look = enu(centre)
        distance = TOP_DOWN_HEIGHT_PER_M * extent
        if self.view == "top":  # straight down is no orbit (up would be the view's axis): a hair south
            offset = (0.0, -0.02 * distance, distance)
        else:
            offset = (0.0, -distance * math.cos(ORBIT_TILT_RAD), distance * math.sin(ORBIT_TILT_RAD))
        # position first: viser's position setter carries look_at along by the same step
        self.client.camera.position = (float(look[0]) + offset[0], float(look[1]) + offset[1], offset[2])
        self.client.camera.look_at = look
        self.client.camera.far = max(10.0 * distance, 1000.0)

    def set_camera(self, *, view: CameraView | None = None, follow: bool | None = None) -> None:
        """Top-down or orbit view of what is shown (framed again), and whether the camera follows
        the vehicle of the run shown."""
        with self._lock:
            if follow is not None:
                self.follow = follow
            if view is not None:
                self.view = view
                if self._shown is not None:
                    p = self._playback
                    around = None if p is None else 3.0 * p.scenario.sonar.range_m
                    self._set_camera(self._shown, around_start_m=around)

    def _follow(self, north_m: float, east_m: float) -> None:
        """Keep the camera's offset from what it looks at, and look at the vehicle."""
        assert self.client is not None
        camera = self.client.camera
        offset = np.asarray(camera.position) - np.asarray(camera.look_at)
        look = enu((north_m, east_m)).astype(np.float64)
        camera.position = look + offset  # carries look_at along: then put it on the vehicle exactly
        camera.look_at = look

    # ---- playback ---------------------------------------------------------------------------------
    def play(
        self, run_id: str, table: NDArray[np.float64], replay: Replay, mission: Mission, speed: float
    ) -> None:
        """Replay a finished run from its start at ``speed`` x real time."""
        scenario = compile_flight(mission)
        with self._lock:
            self._playback = _Playback(run_id, table, replay, scenario, GridPlayer(replay), speed=speed,
                                       mission=mission)
            self._start_playback()

    def watch(self, run_id: str, source: Any, mission: Mission, scenario: Scenario) -> None:
        """Show a live run as it flies (``server.live.runs.LiveSource``: its rows, pings and grid so
        far); the tick follows the flight, and pausing it is the run's (``/api/runs/{id}/pause``)."""
        with self._lock:
            self._playback = _Playback(run_id, source.table, source, scenario, source.grid, mission=mission,
                                       live=source)
            self._start_playback()

    def _start_playback(self) -> None:
        """Draw the playback's mission and moving nodes from its start (a new client too)."""
        p = self._playback
        assert p is not None and p.mission is not None
        self._compare, self._compare_scene, self._draft = [], None, None
        p.trail, p.trail_rows, p.pings_shown = [], 0, -1
        if isinstance(p.replay, Replay):
            p.grid = GridPlayer(p.replay)  # drawn from nothing: every tile again
        if self.client is None:
            return
        self._draw_mission(p.mission, editable=False, moving=False)
        p.nodes = self._draw_vehicle(p.mission, p.scenario)
        p.current_scale = self._draw_current(p.mission, 0.0, p.scenario)
        self._set_camera(p.mission, around_start_m=3.0 * p.scenario.sonar.range_m)
        if p.t_s > 0.0 or (p.live is not None and p.live.n_rows > 0):
            self._render(p, rewind=True)

    def control(
        self, *, playing: bool | None = None, speed: float | None = None, t_s: float | None = None
    ) -> None:
        with self._lock:
            p = self._playback
            if p is None:
                return
            if playing is not None:
                p.playing = playing
            if speed is not None:
                p.speed = speed
            if t_s is not None:
                p.t_s = min(max(t_s, 0.0), p.duration_s)
                self._render(p, rewind=True)

    def compare(self, mission: Mission, runs: list[tuple[str, str, NDArray[np.float64]]]) -> None:
        """Overlay ``(run_id, label, table)`` trajectories on ``mission`` (no playback)."""
        with self._lock:
            self._playback = None
            self._draft = None
            self._compare = [run_id for run_id, _, _ in runs]
            self._compare_scene = (mission, runs)
            self._draw_compare()

    def _draw_compare(self) -> None:
        if self.client is None or self._compare_scene is None:
            return
        mission, runs = self._compare_scene
        self._draw_mission(mission, editable=False)
        with self.client.atomic():
            for k, (_, label, table) in enumerate(runs):
                colour = COMPARE_COLOURS[k % len(COMPARE_COLOURS)]
                ne = table[:, [_COL["north_m"], _COL["east_m"]]]
                self.client.scene.add_line_segments(
                    f"/compare/{k}", polyline_segments(ne, -0.1), colour, thickness=0.35
                )
                end = enu(ne[-1], -0.1)
                self.client.scene.add_label(f"/compare/{k}_label", label, position=end)

    # ---- the viewer's browser tab -----------------------------------------------------------------
    def attach(self, client: viser.ClientHandle) -> None:
        """Bind the viser client of this session's tab (a reload brings a new one) and draw the
        session's scene into it from scratch."""
        with self._lock:
            self.client = client
            self.used_s = time.monotonic()
            client.scene.set_up_direction("+z")
            client.scene.on_click()(self._on_scene_click)
            self._handles = []
            if self._playback is not None:
                self._start_playback()
            elif self._compare_scene is not None:
                self._draw_compare()
            elif self._draft is not None:
                try:
                    self._draw_mission(Mission.model_validate(self._draft), editable=True)
                except ValueError:  # an edit left the draft invalid: nothing to draw until it is fixed
                    pass

    def detach(self, client: viser.ClientHandle) -> None:
        with self._lock:
            if self.client is not None and self.client.client_id == client.client_id:
                self.client = None
                self._handles = []
                if self._playback is not None:
                    self._playback.nodes = {}
                self.used_s = time.monotonic()

    def _draw_vehicle(self, mission: Mission, scenario: Scenario) -> dict[str, Any]:
        """The run's moving nodes; their handles are updated in place every frame."""
        assert self.client is not None
        scene = self.client.scene
        verts, faces = torpedo_mesh(float(mission.vehicle.length_m))
        nodes: dict[str, Any] = {}
        with self.client.atomic():
            nodes["vehicle"] = scene.add_frame(
                "/run/vehicle", show_axes=False, position=enu(mission.start.position_m)
            )
            scene.add_mesh_simple("/run/vehicle/hull", verts, faces, color=(250, 200, 40))
            # findable at any zoom: a label keeps its size on screen
            scene.add_label("/run/vehicle/label", "AUV", position=(0.0, 0.0, 1.5), anchor="bottom-center")
            for ring, ring_m in enumerate((0.5 * scenario.sonar.range_m, scenario.sonar.range_m)):
                scene.add_line_segments(f"/run/vehicle/range_ring_{ring}",
                                        polyline_segments(circle_points((0.0, 0.0), ring_m), -0.15),
                                        (200, 150, 40), thickness=0.12)
                scene.add_label(f"/run/vehicle/range_label_{ring}", f"{ring_m:g} m",
                                position=(0.0, -ring_m, 0.2), anchor="center-left")
            fan_v, fan_f = fan_mesh(scenario.sonar.range_m, scenario.sonar.sector_rad)
            fan_v[:, 1] *= -1.0  # starboard (positive beam angles) is -y in the Z-up frame
            scene.add_mesh_simple(
                "/run/vehicle/sonar_fan",
                fan_v,
                fan_f[:, ::-1].copy(),
                color=(255, 230, 120),
                opacity=0.15,
                side="double",
            )
            nodes["beam"] = scene.add_line_segments(
                "/run/vehicle/beam", np.zeros((1, 2, 3), np.float32), (255, 120, 0), thickness=0.2
            )
            nodes["pings"] = scene.add_point_cloud(
                "/run/pings",
                np.zeros((1, 3), np.float32),
                np.zeros((1, 3), np.uint8),
                point_size=0.6,
                precision="float32",
            )
            if isinstance(scenario.task, TargetFollowingTask):
                nodes["target"] = scene.add_icosphere("/run/target", radius=1.0, color=(230, 120, 0))
                nodes["estimate"] = scene.add_icosphere(
                    "/run/target_estimate", radius=0.6, color=(160, 0, 200), visible=False
                )
                nodes["uncertainty"] = scene.add_line_segments(
                    "/run/target_uncertainty",
                    polyline_segments(circle_points((0.0, 0.0), 1.0)),
                    (160, 0, 200),
                    thickness=0.15,
                    visible=False,
                )
            nodes.update(_moving_obstacle_nodes(scene, scenario))
        return nodes

    def tick(self) -> None:
        """One frame of the tick thread: a replay moves on by ``speed`` x TICK_S, a live run's view
        to where the flight is."""
        with self._lock:
            p = self._playback
            if p is None:
                return
            if p.live is not None:
                if p.live.n_rows == 0:  # nothing flown yet
                    return
                # frames come a second of mission at a time: move smoothly towards the newest at the
                # flight's pace (a tick behind it), or jump when far behind (at "max")
                p.table = p.live.table
                if p.live.revision != p.revision:
                    self._changed(p)
                newest = p.live.t_s
                if newest != p.t_s:
                    step_s = p.live.speed * TICK_S
                    p.t_s = newest if newest - p.t_s > 2.0 * max(step_s, 1.0) else min(p.t_s + step_s, newest)
                    self._render(p)
            elif p.playing:
                if p.t_s >= p.duration_s:
                    p.playing = False
                else:
                    p.t_s = min(p.t_s + p.speed * TICK_S, p.duration_s)
                    self._render(p)

    def _changed(self, p: _Playback) -> None:
        """The live run's mission has a new change: its obstacles as they now are, in time."""
        live = p.live
        assert live is not None
        p.revision = live.revision
        if live.mission is None or live.scenario is None:
            return
        p.mission, p.scenario = live.mission, live.scenario
        client = self.client
        if client is None or not p.nodes:
            return
        moved = {c.index for c in p.mission.environment.changes if c.kind == "move_obstacle"}
        with client.atomic():
            for key in [k for k in p.nodes if k.startswith("obstacle_")]:
                p.nodes.pop(key).remove()
            for o, obstacle in enumerate(p.mission.environment.obstacles):
                if o in moved and obstacle.shape == "circle":  # drawn where it is at its time instead
                    ring = polyline_segments(circle_points((0.0, 0.0), obstacle.radius_m))
                    client.scene.add_line_segments(f"/mission/obstacles/{o}", ring, (40, 40, 40),
                                                   thickness=0.4, position=enu(obstacle.center_m),
                                                   visible=False)
            p.nodes.update(_moving_obstacle_nodes(client.scene, p.scenario))

    def _render(self, p: _Playback, rewind: bool = False) -> None:
        """Send the scene at ``p.t_s`` (one atomic batch of small updates)."""
        client = self.client
        if client is None or not p.nodes:
            return
        t = p.table
        row = max(int(np.searchsorted(t[:, _COL["t_s"]], p.t_s, side="right")) - 1, 0)
        north, east, yaw = _pose_at(t, row, p.t_s)
        with client.atomic():
            vehicle = p.nodes["vehicle"]
            vehicle.position = enu((north, east))
            vehicle.wxyz = yaw_quaternion(yaw)
            if self.follow:
                self._follow(north, east)
            self._render_trail(p, row, rewind)
            self._render_pings(p)
            self._render_grid(p, rewind)
            self._render_target(p, row)
            self._render_moving_obstacles(p)
            self._render_current(p)
        p.frames_sent += 1

    def _render_current(self, p: _Playback) -> None:
        """A current that changes in time is redrawn every CURRENT_EVERY_S of mission time."""
        if p.mission is None or p.current_scale is None or p.scenario.current.times_s.size < 2:
            return
        bucket = int(p.t_s // CURRENT_EVERY_S)
        if bucket != p.current_bucket:
            p.current_bucket = bucket
            self._draw_current(p.mission, p.t_s, p.scenario, p.current_scale)

    def _render_trail(self, p: _Playback, row: int, rewind: bool) -> None:
        assert self.client is not None
        if rewind or row < p.trail_rows:
            for handle in p.trail:
                handle.remove()
            p.trail, p.trail_rows = [], 0
        ne = p.table[: row + 1, [_COL["north_m"], _COL["east_m"]]]
        while p.trail_rows < row:
            chunk = p.trail_rows // TRAIL_CHUNK
            start = chunk * TRAIL_CHUNK
            stop = min(start + TRAIL_CHUNK, row)
            segments = polyline_segments(ne[start : stop + 1], -0.05)
            if chunk < len(p.trail):
                p.trail[chunk].points = segments
            else:
                p.trail.append(
                    self.client.scene.add_line_segments(
                        f"/run/trail/{chunk}", segments, (255, 80, 0), thickness=0.25
                    )
                )
            p.trail_rows = stop

    def _render_pings(self, p: _Playback) -> None:
        pings = p.replay.pings
        upto = int(np.searchsorted(pings[:, P_T], p.t_s, side="right"))
        if upto == p.pings_shown:
            return
        p.pings_shown = upto
        recent = np.asarray(pings[max(upto - PINGS_SHOWN, 0) : upto], dtype=np.float32)
        points, _ = ping_returns(recent)
        colours = ping_colours(recent)
        if len(points) == 0:
            points, colours = np.zeros((1, 2)), np.zeros((1, 3), np.uint8)
        cloud = p.nodes["pings"]
        cloud.points = enu(points, -0.2)
        cloud.colors = colours
        if upto:
            last = pings[upto - 1]
            reach = float(last[5]) if math.isfinite(float(last[5])) else float(p.scenario.sonar.range_m)
            beam = float(last[4])
            p.nodes["beam"].points = np.array(
                [[[0.0, 0.0, 0.2], [reach * math.cos(beam), -reach * math.sin(beam), 0.2]]], np.float32
            )

    def _render_grid(self, p: _Playback, rewind: bool = False) -> None:
        assert self.client is not None
        changed = p.grid.advance_to(p.t_s)
        if rewind and p.live is not None:  # a live grid only moves on: redraw every cell it has
            changed = np.union1d(changed, np.flatnonzero((p.grid.occupied != 0) | (p.grid.empty != 0)))
        if changed.size == 0:
            return
        rows, cols = p.replay.grid_shape
        origin_n, origin_e, cell = p.replay.grid_layout[:3]
        occupied = p.grid.occupied.reshape(rows, cols)
        empty = p.grid.empty.reshape(rows, cols)
        tiles = set(zip((changed // cols) // TILE_CELLS, (changed % cols) // TILE_CELLS, strict=True))
        for ti, tj in sorted(tiles):
            i0, j0 = int(ti) * TILE_CELLS, int(tj) * TILE_CELLS
            occ = occupied[i0 : i0 + TILE_CELLS, j0 : j0 + TILE_CELLS]
            emp = empty[i0 : i0 + TILE_CELLS, j0 : j0 + TILE_CELLS]
            h, w = occ.shape
            centre = enu((origin_n + (i0 + h / 2.0) * cell, origin_e + (j0 + w / 2.0) * cell), -0.3)
            self.client.scene.add_image(
                f"/run/grid/{ti}_{tj}",
                grid_tile_rgba(occ, emp),
                w * cell,
                h * cell,
                format="png",
                position=centre,
                cast_shadow=False,
                receive_shadow=False,
            )

    def _render_target(self, p: _Playback, row: int) -> None:
        task = p.scenario.task
        if not isinstance(task, TargetFollowingTask):
            return
        p.nodes["target"].position = enu(np.asarray(task.target.position_at(p.t_s)).reshape(2))
        est = p.table[row, [_COL["target_est_north_m"], _COL["target_est_east_m"]]]
        radius = float(p.table[row, _COL["theta_ur"]])
        visible = bool(np.all(np.isfinite(est)))
        estimate, ring = p.nodes["estimate"], p.nodes["uncertainty"]
        estimate.visible = visible
        ring.visible = visible and math.isfinite(radius) and radius > 0.0
        if visible:
            estimate.position = enu(est)
            ring.position = enu(est)
            if ring.visible:
                ring.scale = radius  # the ring is drawn with radius 1

    def _render_moving_obstacles(self, p: _Playback) -> None:
        circles = p.scenario.world.circles
        for key, handle in p.nodes.items():
            if key.startswith("obstacle_"):
                k = int(key.removeprefix("obstacle_"))
                handle.position = enu(circles[k, 0:2] + p.t_s * circles[k, 3:5])
                handle.visible = bool(circles[k, 5] <= p.t_s < circles[k, 6])


class LiveView:
    """The live view: one viser server on loopback, and a ``LiveSession`` per viewer.

    A browser tab asks for a session (``POST /api/live/sessions``) and opens viser's page with its
    websocket at ``/viser?session=ID``; the app's relay checks the origin and token and connects to
    viser at ``/<secret>/<ID>``, where the secret is drawn at start and never leaves the process.
    A viser client that connects without it (anything else on the machine that finds the port) is
    closed before it is given a scene: all drawing is per client, into the client of its session.
    """

    def __init__(self) -> None:
        self.server: viser.ViserServer | None = None
        self.port = 0
        self._secret = secrets.token_urlsafe(24)
        self._sessions: dict[str, LiveSession] = {DEFAULT_SESSION: LiveSession(DEFAULT_SESSION)}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ---- lifecycle --------------------------------------------------------------------------------
    def start(self) -> None:
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner with its port: not for users
            server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False, label="AUV Mission Studio")
        server.gui.configure_theme(
            control_width="small",
            show_share_button=False,
            show_logo=False,
            dark_mode=False,
            brand_color=(20, 90, 160),
        )
        server.gui.set_panel_label("AUV Mission Studio")
        server.gui.main_panel.dock_right()
        server.gui.main_panel.minimize()  # viser's own panel (scene tree, canvas tools): on request only
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)
        self.server = server
        self.port = server.get_port()
        self._thread = threading.Thread(target=self._tick_forever, name="auv-studio-live-view", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self.server is not None:
            with contextlib.redirect_stdout(io.StringIO()):  # viser prints "Server stopped"
                self.server.stop()

    # ---- sessions ---------------------------------------------------------------------------------
    def upstream_path(self, session_id: str) -> str:
        """Where the relay connects to viser for ``session_id`` (secret included)."""
        return f"/{self._secret}/{session_id}"

    def create_session(self) -> LiveSession | None:
        """A new session, or None when MAX_SESSIONS are in use by open tabs."""
        with self._lock:
            if len(self._sessions) >= MAX_SESSIONS:
                idle = [x for x in self._sessions.values() if x.client is None and x.id != DEFAULT_SESSION]
                if not idle:
                    return None
                del self._sessions[min(idle, key=lambda x: x.used_s).id]
            session = LiveSession(secrets.token_urlsafe(12))
            self._sessions[session.id] = session
            return session

    def session(self, session_id: str | None) -> LiveSession | None:
        with self._lock:
            found = self._sessions.get(session_id or DEFAULT_SESSION)
        if found is not None:
            found.used_s = time.monotonic()
        return found

    def sessions(self) -> list[dict[str, Any]]:
        with self._lock:
            sessions = list(self._sessions.values())
        return [session.state() for session in sessions]

    # ---- viser's clients --------------------------------------------------------------------------
    def _connection_path(self, client_id: int) -> str | None:
        """The path a viser client's websocket asked for. viser 1.1.1 keeps the connection, with
        its request, by client id (a private table: the locked version is the one tested)."""
        assert self.server is not None
        connection = self.server._websock_server._live_connections.get(client_id)  # noqa: SLF001
        request = getattr(connection, "request", None)
        return None if request is None else str(request.path)

    async def _on_connect(self, client: viser.ClientHandle) -> None:
        path = self._connection_path(client.client_id) or ""
        secret, _, session_id = path.lstrip("/").partition("/")
        session = self.session(session_id) if secrets.compare_digest(secret, self._secret) else None
        if session is None:
            log.warning("a viser client connected without the relay's secret: closed")
            assert self.server is not None
            connection = self.server._websock_server._live_connections.get(client.client_id)  # noqa: SLF001
            if connection is not None:
                await connection.close(1008)
            return
        await asyncio.to_thread(session.attach, client)

    async def _on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            sessions = list(self._sessions.values())
        for session in sessions:
            session.detach(client)

    def _tick_forever(self) -> None:
        next_tick = time.perf_counter()
        while not self._stop.is_set():
            next_tick += TICK_S
            with self._lock:
                sessions = list(self._sessions.values())
            for session in sessions:
                try:
                    session.tick()
                except Exception:  # a bad frame must not end the live view
                    log.exception("live view frame failed (session %s)", session.id)
            delay = next_tick - time.perf_counter()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_tick = time.perf_counter()


def _moving_obstacle_nodes(scene: Any, scenario: Scenario) -> dict[str, Any]:
    """A ring per circle row that moves, or that a timed change adds or moves (shown in its time)."""
    circles = scenario.world.circles
    timed = np.isfinite(circles[:, 5]) | np.isfinite(circles[:, 6])
    nodes = {}
    for k in np.flatnonzero((np.hypot(circles[:, 3], circles[:, 4]) > 0.0) | timed):
        nodes[f"obstacle_{k}"] = scene.add_line_segments(
            f"/run/moving_obstacles/{k}",
            polyline_segments(circle_points((0.0, 0.0), circles[k, 2])),
            (40, 40, 40),
            thickness=0.4,
            position=enu(circles[k, 0:2]),
            visible=not bool(timed[k]),
        )
    return nodes


def mission_bounds_m(mission: Mission) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """South-west and north-east corners (north, east) of what the mission draws: start, route,
    walls, obstacles and the target's track."""
    points: list[Any] = [mission.start.position_m, *(mission.route.waypoints_m or [])]
    for wall in mission.environment.walls:
        points += list(wall.points_m)
    for obstacle in mission.environment.obstacles:
        if obstacle.shape == "circle":
            r = obstacle.radius_m
            points += [[obstacle.center_m[0] - r, obstacle.center_m[1] - r],
                       [obstacle.center_m[0] + r, obstacle.center_m[1] + r]]
        else:
            points += list(obstacle.points_m)
    target = getattr(mission.task, "target", None)
    if target is not None:
        points += [sample.position_m for sample in target.track]
    ne = np.asarray(points, dtype=np.float64)
    return ne.min(axis=0), ne.max(axis=0)


def _pose_at(table: NDArray[np.float64], row: int, t_s: float) -> tuple[float, float, float]:
    """North, east (m) and yaw (rad) at ``t_s``, between trajectory rows ``row`` and ``row + 1``: frames
    come at 20 Hz, steps at 1/dt (5 Hz by default), so a 1x replay moves smoothly."""
    a = table[row]
    if row + 1 >= table.shape[0]:
        return float(a[_COL["north_m"]]), float(a[_COL["east_m"]]), math.radians(a[_COL["heading_deg"]])
    b = table[row + 1]
    span = b[_COL["t_s"]] - a[_COL["t_s"]]
    f = min(max((t_s - a[_COL["t_s"]]) / span, 0.0), 1.0) if span > 0 else 0.0
    turn = (b[_COL["heading_deg"]] - a[_COL["heading_deg"]] + 180.0) % 360.0 - 180.0
    return (
        float(a[_COL["north_m"]] + f * (b[_COL["north_m"]] - a[_COL["north_m"]])),
        float(a[_COL["east_m"]] + f * (b[_COL["east_m"]] - a[_COL["east_m"]])),
        math.radians(a[_COL["heading_deg"]] + f * turn),
    )


def speed_value(speed: float | str) -> float:
    """``1``, ``10`` ... or ``"max"`` as a playback factor."""
    return MAX_SPEED if speed == "max" else float(speed)
