"""Live runs: a run flown in the service's process in step with the clock, watched as it flies.

``POST /api/runs`` with ``"live": true`` flies the run here instead of in a worker: the same
``server.jobs.tasks.fly_scenario`` (so a finished live run is the batch run of its mission and seed, bit
for bit), with a watch on every frame (``GRID_EVERY_STEPS`` steps, 1 s of mission at the default
``dt_s``) that

- holds the flight back to ``speed`` times real time (1, 10, or ``"max"``: as fast as it flies),
  waits while it is paused, and ends it when it is stopped (a stopped run is stored like any run,
  ``summary.stopped`` true, up to where it stopped);
- publishes a ``step`` event (time, position, heading, speed, the metrics so far) to every
  subscriber of ``GET /api/runs/{id}/events`` (server-sent events), and ``end`` when it is over;
- grows a ``LiveSource`` the live view's sessions draw from: the trajectory so far, the pings so
  far, the grid cells each frame changed.

While it flies the operator can change the current and add or move a circle obstacle
(``POST /api/runs/{id}/changes``). A change is stamped half a step after the last frame shown and
appended to the mission's ``environment.changes``; the flight then starts again from t = 0 on the
mission with its changes, at full speed and unseen up to the frame it had shown (the same steps:
nothing has changed before then), and goes on from there in step with the clock. So the run that
is stored is a flight of the recorded mission from start to end, what a batch run of it gives.

Nothing here imports viser: the scene is ``server.live.view``'s.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from missions.schema import Mission, load_mission
from missions.trajectory_export import TRAJECTORY_COLUMNS, history_table
from planner.run_metrics import compute_metrics
from planner.scenario import Scenario
from planner.sim_result import SimProgress, SimResult
from planner.simulator import grid_layout_for
from planner.state import H_T
from server.jobs.tasks import fly_scenario
from server.live.replay import GridRecorder

__all__ = ["LiveRun", "LiveRuns", "LiveSource", "LiveGrid", "MAX_LIVE_RUNS", "Subscriber"]

log = logging.getLogger("auv_studio.live_runs")

MAX_LIVE_RUNS = 4  # flying at once: each takes a share of the service's own process
METRICS_EVERY_S = 0.5  # wall seconds between two computations of the metrics so far
EVENTS_KEPT = 64  # per subscriber: a slow reader misses old steps, never the end
_COL = {name: k for k, name in enumerate(TRAJECTORY_COLUMNS)}


class LiveGrid:
    """The evidential grid of a live run as the view draws it (``server.live.replay.GridPlayer``'s
    interface): ``occupied``/``empty`` flat float32 masses, ``advance_to`` the cells changed since
    the last call (a live grid only moves forward, so the time asked for is where the run is)."""

    def __init__(self, rows: int, cols: int) -> None:
        self.occupied = np.zeros(rows * cols, dtype=np.float32)
        self.empty = np.zeros(rows * cols, dtype=np.float32)
        self._pending: list[NDArray[np.int32]] = []
        self._lock = threading.Lock()

    def push(self, index: NDArray[np.int32], occupied_u8: NDArray[np.uint8],
             empty_u8: NDArray[np.uint8]) -> None:
        with self._lock:
            self.occupied[index] = occupied_u8 / 255.0
            self.empty[index] = empty_u8 / 255.0
            self._pending.append(index)

    def advance_to(self, _t_s: float) -> NDArray[np.int64]:
        with self._lock:
            pending, self._pending = self._pending, []
        if not pending:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate(pending)).astype(np.int64)


@dataclass
class LiveSource:
    """What a live run has flown so far, in the shapes the live view replays finished runs from:
    ``table`` rows (``TRAJECTORY_COLUMNS``) up to ``n_rows``, ``pings`` up to ``n_pings``."""

    table_rows: NDArray[np.float64]
    grid: LiveGrid
    grid_layout: NDArray[np.float64]
    n_rows: int = 0  # none until the first frame
    speed: float = 1.0  # the flight's pace (inf: as fast as it flies)
    ping_rows: NDArray[np.float64] | None = None
    n_pings: int = 0
    mission: Mission | None = None  # what is flown, its changes so far: the view redraws on a new revision
    scenario: Scenario | None = None
    revision: int = 0

    @property
    def table(self) -> NDArray[np.float64]:
        return self.table_rows[: self.n_rows]

    @property
    def pings(self) -> NDArray[np.float64]:
        if self.ping_rows is None:
            return np.zeros((0, 7))
        return self.ping_rows[: self.n_pings]

    @property
    def grid_shape(self) -> tuple[int, int]:
        return int(self.grid_layout[3]), int(self.grid_layout[4])

    @property
    def t_s(self) -> float:
        return float(self.table_rows[self.n_rows - 1, _COL["t_s"]]) if self.n_rows else 0.0


class Subscriber:
    """One reader of a run's events (an SSE response) on its event loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self.events: collections.deque[tuple[str, dict[str, Any]]] = collections.deque(maxlen=EVENTS_KEPT)
        self.wake = asyncio.Event()

    def put(self, kind: str, data: dict[str, Any]) -> None:
        """Any thread."""
        try:
            self.loop.call_soon_threadsafe(self._put, kind, data)
        except RuntimeError:  # its loop is closed: nobody reads any more
            pass

    def _put(self, kind: str, data: dict[str, Any]) -> None:
        self.events.append((kind, data))
        self.wake.set()

    async def next(self, timeout_s: float) -> tuple[str, dict[str, Any]] | None:
        """The next event, or None after ``timeout_s`` without one."""
        if not self.events:
            self.wake.clear()
            try:
                await asyncio.wait_for(self.wake.wait(), timeout_s)
            except TimeoutError:
                return None
        return self.events.popleft() if self.events else None


@dataclass
class _Clock:
    """Mission time against wall time: ``origin_s`` is the wall time at which mission time 0 would
    have been at its speed (moved on by a pause)."""

    speed: float
    origin_s: float = field(default_factory=time.monotonic)

    def due_in_s(self, t_s: float) -> float:
        return 0.0 if math.isinf(self.speed) else self.origin_s + t_s / self.speed - time.monotonic()

    def rebase(self, t_s: float) -> None:
        self.origin_s = time.monotonic() - (0.0 if math.isinf(self.speed) else t_s / self.speed)


def _changes_of(mission: Mission | None) -> list[dict[str, Any]]:
    if mission is None:
        return []
    return [c.model_dump(mode="json", exclude_unset=True) for c in mission.environment.changes]


class _Restart(Exception):
    """A change came: fly again from the start with it."""


class LiveRun:
    """One live run: ``start()`` flies it in a thread; ``pause``, ``resume``, ``stop`` and ``change``
    from any thread; ``subscribe`` for its events. ``on_end(run_id, outcome | None, error | None)`` is
    called in the flight's thread when it is over (``outcome``: what ``fly_scenario`` returns; the
    mission flown, with its changes, is ``mission``). ``compile_run(mission)`` makes the scenario of
    the mission changed (the run's planner, seed and rules)."""

    def __init__(self, run_id: str, scenario: Scenario, speed: float,
                 on_end: Callable[[str, dict[str, Any] | None, str | None], None],
                 mission: Mission | None = None,
                 compile_run: Callable[[Mission], Scenario] | None = None) -> None:
        self.run_id = run_id
        self.scenario = scenario
        self.mission = mission
        self._compile_run = compile_run
        self._pending: Mission | None = None  # the mission with a change not flown yet
        self._shown_rows = 0  # a flight started again is unseen up to here
        layout = grid_layout_for(scenario)
        self._layout = layout
        self.source = LiveSource(
            np.full((scenario.sim.n_steps + 1, len(TRAJECTORY_COLUMNS)), np.nan), LiveGrid(*layout.shape),
            np.array([layout.origin_m[0], layout.origin_m[1], layout.cell_m, *layout.shape]))
        self.source.speed = speed
        self.source.mission, self.source.scenario = mission, scenario
        self._on_end = on_end
        self._clock = _Clock(speed)
        self._clock_running = False
        self._cond = threading.Condition()
        self.paused = False
        self.stopping = False
        self.over = False
        self.status = "running"
        self._subscribers: list[Subscriber] = []
        self._last_step: dict[str, Any] | None = None
        self._metrics: dict[str, Any] = {}
        self._metrics_at = -math.inf
        self._thread = threading.Thread(target=self._fly, name=f"auv-studio-live-{run_id}", daemon=True)

    # ---- control (any thread) ---------------------------------------------------------------------
    @property
    def speed(self) -> float:
        return self._clock.speed

    def start(self) -> None:
        self._thread.start()

    def pause(self) -> None:
        with self._cond:
            self.paused = True
            self._cond.notify_all()
        self._publish("status", self.describe())

    def resume(self) -> None:
        with self._cond:
            if self.paused:
                self.paused = False
                if self._clock_running:
                    self._clock.rebase(self.source.t_s)
            self._cond.notify_all()
        self._publish("status", self.describe())

    def stop(self) -> None:
        with self._cond:
            self.stopping = True
            self._cond.notify_all()

    def change(self, change: dict[str, Any]) -> dict[str, Any]:
        """Record ``change`` (a ``missions.environment.Change`` without its time) half a step after
        the last frame shown; the flight starts again with it. Returns the change as recorded.

        Raises:
            RuntimeError: the run is over, or it cannot take changes (no mission to change).
            MissionError: the change does not fit the mission (e.g. no such obstacle).
        """
        with self._cond:
            if self.over or self.stopping or self.mission is None or self._compile_run is None:
                raise RuntimeError("the run is not flying")
            base = self._pending or self.mission
            t_s = self.source.t_s + 0.5 * self.scenario.sim.dt_s if self.source.n_rows else 0.0
            recorded = {**change, "t_s": t_s}
            document = base.model_dump(mode="json", exclude_unset=True)
            environment = document.setdefault("environment", {})
            environment["changes"] = [*environment.get("changes", []), recorded]
            self._pending = load_mission(document)  # MissionError: said at the change's path
            self._cond.notify_all()
        self._publish("change", recorded)
        return recorded

    @property
    def changes(self) -> list[dict[str, Any]]:
        """The changes recorded so far, with their times (the last may not be flown yet)."""
        return _changes_of(self._pending or self.mission)

    @property
    def flown_changes(self) -> list[dict[str, Any]]:
        """The changes of the mission flown (what the stored run holds)."""
        return _changes_of(self.mission)

    def join(self, timeout_s: float | None = None) -> None:
        self._thread.join(timeout_s)

    def describe(self) -> dict[str, Any]:
        """``{"t_s", "paused", "speed", "over"}``: what a run record shows of a live run."""
        return {"t_s": round(self.source.t_s, 3), "paused": self.paused,
                "speed": "max" if math.isinf(self.speed) else self.speed, "over": self.over,
                "changes": self.changes}

    # ---- events -----------------------------------------------------------------------------------
    def subscribe(self, loop: asyncio.AbstractEventLoop) -> Subscriber:
        subscriber = Subscriber(loop)
        with self._cond:
            self._subscribers.append(subscriber)
            last = self._last_step
        if last is not None:  # a late reader starts from where the run is
            subscriber.put("step", last)
        return subscriber

    def unsubscribe(self, subscriber: Subscriber) -> None:
        with self._cond:
            if subscriber in self._subscribers:
                self._subscribers.remove(subscriber)

    def _publish(self, kind: str, data: dict[str, Any]) -> None:
        with self._cond:
            subscribers = list(self._subscribers)
        for subscriber in subscribers:
            subscriber.put(kind, data)

    # ---- the flight (its own thread) --------------------------------------------------------------
    def _fly(self) -> None:
        outcome: dict[str, Any] | None = None
        error: str | None = None
        try:
            outcome = self._fly_with_changes()
        except Exception as exc:  # reported as the run's error, like a worker's failure
            log.exception("live run %s failed", self.run_id)
            error = f"{type(exc).__name__}: {exc}"
        self.status = "failed" if outcome is None else "succeeded"
        try:
            self._on_end(self.run_id, outcome, error)  # stored first: a reader told "over" reads the store
        finally:
            self.over = True
            end = {"status": self.status, "error": error,
                   "metrics": None if outcome is None else outcome["metrics"],
                   "stopped": bool(outcome and outcome["summary"]["stopped"])}
            self._publish("end", end)

    def _fly_with_changes(self) -> dict[str, Any]:
        """Fly until the end, again from the start after each change (see the module docstring)."""
        while True:
            try:
                return fly_scenario(self.scenario, self._watch)
            except _Restart:
                pass
            with self._cond:
                mission, self._pending = self._pending, None
                assert mission is not None and self._compile_run is not None
            scenario = self._compile_run(mission)
            with self._cond:
                self.mission, self.scenario = mission, scenario
                self._shown_rows = self.source.n_rows
                self.source.mission, self.source.scenario = mission, scenario
                self.source.revision += 1

    def _watch(self, progress: SimProgress, recorder: GridRecorder) -> bool:
        """After each frame: grow the source, publish the step, keep to the clock; False stops. A
        change pending ends this flight (``_Restart``); a flight started again is unseen, and not held
        to the clock, up to the rows already shown."""
        with self._cond:
            if self._pending is not None and not self.stopping:
                raise _Restart
            if self._shown_rows:
                done = int(np.count_nonzero(np.isfinite(progress.history[0, :progress.step + 1, H_T])))
                if done <= self._shown_rows:
                    return True
                self._shown_rows = 0
                self._clock.rebase(self.source.t_s)  # go on in step with the clock from where it was
            self._grow(progress, recorder)  # under the lock: a change is timed after what is shown
        step = self._step_event(progress)
        with self._cond:
            self._last_step = step
        self._publish("step", step)
        return self._keep_time(self.source.t_s)

    def _grow(self, progress: SimProgress, recorder: GridRecorder) -> None:
        src = self.source
        n = progress.step + 1
        done_rows = int(np.count_nonzero(np.isfinite(progress.history[0, :n, H_T])))
        src.table_rows[src.n_rows:done_rows] = history_table(progress.history[0, src.n_rows:done_rows])
        src.n_rows = max(src.n_rows, done_rows)
        if progress.pings is not None and progress.n_pings is not None:
            src.ping_rows = progress.pings[0]
            src.n_pings = int(progress.n_pings[0])
        src.grid.push(recorder.index[-1], recorder.occupied[-1], recorder.empty[-1])

    def _step_event(self, progress: SimProgress) -> dict[str, Any]:
        row = self.source.table[-1]
        last = progress.step >= progress.n_steps or bool(np.all(progress.done))
        if last or time.monotonic() - self._metrics_at >= METRICS_EVERY_S:
            self._metrics = self._metrics_so_far(progress)
            self._metrics_at = time.monotonic()

        def value(name: str) -> float | None:
            v = float(row[_COL[name]])
            return round(v, 4) if math.isfinite(v) else None

        return {"run_id": self.run_id, "step": self.source.n_rows - 1, "t_s": value("t_s"),
                "position_m": [value("north_m"), value("east_m")], "heading_deg": value("heading_deg"),
                "speed_mps": value("speed_mps"), "paused": self.paused, "metrics": self._metrics}

    def _metrics_so_far(self, progress: SimProgress) -> dict[str, Any]:
        """The metrics of the rows flown so far (``grid_iou`` skipped; ``reached_goal`` and
        ``track_losses`` are the run's at its end, so not given here)."""
        n_rows = self.source.n_rows
        partial = SimResult(
            scenario=self.scenario, history=progress.history[:1], n_rows=np.array([n_rows], dtype=np.int64),
            pings=None, grid_layout=self._layout, grid_occupied=progress.grid_occupied[:1],
            grid_empty=progress.grid_empty[:1], track_losses=np.zeros(1, dtype=np.int64),
            reached_goal=np.zeros(1, dtype=bool), stopped=False, final_state={})
        metrics = compute_metrics(partial, 0, with_grid=False)
        for final_only in ("reached_goal", "track_losses", "grid_iou"):
            metrics.pop(final_only, None)
        return metrics

    def _keep_time(self, t_s: float) -> bool:
        """Wait until ``t_s`` is due on the clock, and while paused; False once stopped. The clock
        starts at the first frame (loading the kernel before it is not mission time)."""
        with self._cond:
            if not self._clock_running:
                self._clock.rebase(t_s)
                self._clock_running = True
            while not self.stopping and self._pending is None:
                if self.paused:
                    self._cond.wait(0.5)
                    continue
                delay = self._clock.due_in_s(t_s)
                if delay <= 0.0:
                    break
                self._cond.wait(delay)  # a pause or stop wakes it
            return not self.stopping


class LiveRuns:
    """The live runs of a service, flying or recently over, by run id."""

    def __init__(self) -> None:
        self._runs: dict[str, LiveRun] = {}
        self._lock = threading.Lock()

    def flying(self) -> int:
        with self._lock:
            return sum(1 for run in self._runs.values() if not run.over)

    def add(self, run: LiveRun) -> None:
        with self._lock:
            for run_id in [k for k, r in self._runs.items() if r.over]:
                del self._runs[run_id]  # the store has what they left
            self._runs[run.run_id] = run

    def get(self, run_id: str) -> LiveRun | None:
        with self._lock:
            return self._runs.get(run_id)

    def stop_all(self, timeout_s: float = 5.0) -> None:
        with self._lock:
            runs = list(self._runs.values())
        for run in runs:
            run.stop()
        for run in runs:
            run.join(timeout_s)
