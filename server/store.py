"""The studio's SQLite store: missions, rule sets, runs and jobs, in one file (WAL).

Every write is one transaction (``BEGIN IMMEDIATE`` .. ``COMMIT``), so a crash or a ``kill -9``
leaves either the old or the new row, never half of one. WAL with ``synchronous=NORMAL`` survives
a killed process without losing a committed transaction. JSON documents are stored as text, a
run's trajectory as a compressed ``.npz`` blob, a job's checkpoint as opaque bytes.

The store is used from the service's event-loop thread; a lock makes it safe from others too.
"""

from __future__ import annotations

import json
import secrets
import sqlite3
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal

__all__ = ["Store", "Page", "STATUSES", "ACTIVE_STATUSES", "TERMINAL_STATUSES", "Status", "new_id", "utc_now"]

Status = Literal["queued", "running", "succeeded", "failed", "cancelled", "interrupted"]
STATUSES: tuple[Status, ...] = ("queued", "running", "succeeded", "failed", "cancelled", "interrupted")
ACTIVE_STATUSES = frozenset({"queued", "running"})
TERMINAL_STATUSES = frozenset({"succeeded", "failed", "cancelled"})

_SCHEMA = """
CREATE TABLE IF NOT EXISTS missions (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    name TEXT NOT NULL,
    task_kind TEXT NOT NULL,
    revision INTEGER NOT NULL,
    body TEXT NOT NULL,
    created_at TEXT NOT NULL,
    updated_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS rules (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    name TEXT NOT NULL,
    planner_kind TEXT NOT NULL,
    document TEXT NOT NULL,
    job_id TEXT,
    created_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS runs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    mission_id TEXT,
    mission_name TEXT NOT NULL,
    mission TEXT NOT NULL,
    planner TEXT NOT NULL,
    seed INTEGER NOT NULL,
    rules_id TEXT,
    rules TEXT,
    status TEXT NOT NULL,
    metrics TEXT,
    summary TEXT,
    trajectory BLOB,
    replay BLOB,
    error TEXT,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT
);
CREATE INDEX IF NOT EXISTS runs_by_status ON runs (status, seq);
CREATE INDEX IF NOT EXISTS runs_by_mission ON runs (mission_id, seq);
CREATE TABLE IF NOT EXISTS jobs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    kind TEXT NOT NULL,
    title TEXT NOT NULL DEFAULT '',
    request TEXT NOT NULL,
    status TEXT NOT NULL,
    progress TEXT NOT NULL,
    result TEXT,
    checkpoint BLOB,
    error TEXT,
    idempotency_key TEXT UNIQUE,
    request_sha256 TEXT NOT NULL,
    version INTEGER NOT NULL DEFAULT 0,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT,
    updated_at TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS jobs_by_status ON jobs (status, seq);
"""

_JSON_COLUMNS = frozenset({"metrics", "summary", "request", "progress", "result"})


def _sweep_entry(
    result: dict[str, Any] | None, mission: int, planner: str, seed: int
) -> dict[str, Any] | None:
    """The ``{"seed", "run_id"}`` entry of a sweep's result for one mission, planner and seed."""
    missions = (result or {}).get("missions") or []
    if not 0 <= mission < len(missions):
        return None
    for entry in missions[mission]["planners"]:
        if entry["planner"] == planner:
            return next((run for run in entry.get("runs", []) if run["seed"] == seed), None)
    return None


def utc_now() -> str:
    """Now as ISO 8601 UTC with milliseconds (``2026-12-12T13:15:32.123Z``)."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def new_id(prefix: str) -> str:
    """A fresh random id, e.g. ``m_3f2a9c04d1e7b655``."""
    return f"{prefix}_{secrets.token_hex(8)}"


def _dumps(value: Any) -> str:
    return json.dumps(value, separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class Page:
    """One page of a listing; ``next_cursor`` is None on the last page."""

    items: list[dict[str, Any]]
    next_cursor: str | None


def _decode_cursor(cursor: str | None) -> int:
    if cursor is None:
        return 0
    if not cursor.startswith("c") or not cursor[1:].isdigit() or len(cursor) > 20:
        raise ValueError("cursor is not one this service issued")
    return int(cursor[1:])


class Store:
    """The SQLite file of one studio (see the module docstring)."""

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._lock = threading.RLock()
        self._db = sqlite3.connect(path, isolation_level=None, check_same_thread=False, timeout=10.0)
        self._db.row_factory = sqlite3.Row
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute("PRAGMA foreign_keys=ON")
        with self.transaction() as db:
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    db.execute(statement)
            columns = {row["name"] for row in db.execute("PRAGMA table_info(runs)")}
            if "replay" not in columns:  # a store made before runs kept their replay
                db.execute("ALTER TABLE runs ADD COLUMN replay BLOB")
            if "title" not in {row["name"] for row in db.execute("PRAGMA table_info(jobs)")}:
                db.execute("ALTER TABLE jobs ADD COLUMN title TEXT NOT NULL DEFAULT ''")  # made before titles

    def close(self) -> None:
        with self._lock:
            self._db.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One atomic write: everything inside commits together or not at all."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield self._db
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    def _one(self, sql: str, args: Sequence[Any]) -> dict[str, Any] | None:
        with self._lock:
            row = self._db.execute(sql, args).fetchone()
        return None if row is None else self._row(row)

    @staticmethod
    def _row(row: sqlite3.Row) -> dict[str, Any]:
        out = dict(row)
        for key in _JSON_COLUMNS.intersection(out):
            if out[key] is not None:
                out[key] = json.loads(out[key])
        return out

    def _page(
        self, table: str, columns: str, where: str, args: Sequence[Any], limit: int, cursor: str | None
    ) -> Page:
        after = _decode_cursor(cursor)
        sql = f"SELECT seq, {columns} FROM {table} WHERE seq > ?{where} ORDER BY seq LIMIT ?"
        with self._lock:
            rows = self._db.execute(sql, (after, *args, limit + 1)).fetchall()
        items = [self._row(r) for r in rows[:limit]]
        next_cursor = f"c{items[-1]['seq']}" if len(rows) > limit else None
        for item in items:
            del item["seq"]
        return Page(items, next_cursor)

    def count(
        self, table: Literal["missions", "rules", "runs", "jobs"], where: str = "", args: Sequence[Any] = ()
    ) -> int:
        with self._lock:
            return int(self._db.execute(f"SELECT COUNT(*) FROM {table} {where}", args).fetchone()[0])

    # ---- missions ---------------------------------------------------------------------------------
    def insert_mission(self, name: str, task_kind: str, body: str) -> dict[str, Any]:
        now = utc_now()
        row = {
            "id": new_id("m"),
            "name": name,
            "task_kind": task_kind,
            "revision": 1,
            "body": body,
            "created_at": now,
            "updated_at": now,
        }
        with self.transaction() as db:
            db.execute(
                "INSERT INTO missions (id, name, task_kind, revision, body, created_at, updated_at) "
                "VALUES (:id, :name, :task_kind, :revision, :body, :created_at, :updated_at)",
                row,
            )
        return row

    def mission(self, mission_id: str) -> dict[str, Any] | None:
        return self._one(
            "SELECT id, name, task_kind, revision, body, created_at, updated_at FROM missions WHERE id = ?",
            (mission_id,),
        )

    def missions(self, limit: int, cursor: str | None) -> Page:
        return self._page(
            "missions", "id, name, task_kind, revision, created_at, updated_at", "", (), limit, cursor
        )

    def replace_mission(
        self, mission_id: str, name: str, task_kind: str, body: str, expected_revision: int | None
    ) -> dict[str, Any] | Literal["missing", "conflict"]:
        with self.transaction() as db:
            row = db.execute("SELECT revision FROM missions WHERE id = ?", (mission_id,)).fetchone()
            if row is None:
                return "missing"
            if expected_revision is not None and row["revision"] != expected_revision:
                return "conflict"
            db.execute(
                "UPDATE missions SET name = ?, task_kind = ?, body = ?, revision = revision + 1, "
                "updated_at = ? WHERE id = ?",
                (name, task_kind, body, utc_now(), mission_id),
            )
        return self.mission(mission_id) or "missing"

    def delete_mission(
        self, mission_id: str, expected_revision: int | None
    ) -> Literal["deleted", "missing", "conflict"]:
        with self.transaction() as db:
            row = db.execute("SELECT revision FROM missions WHERE id = ?", (mission_id,)).fetchone()
            if row is None:
                return "missing"
            if expected_revision is not None and row["revision"] != expected_revision:
                return "conflict"
            db.execute("DELETE FROM missions WHERE id = ?", (mission_id,))
        return "deleted"

    # ---- rule sets ---------------------------------------------------------------------------------
    def insert_rules(
        self, document: dict[str, Any], job_id: str | None = None, db: sqlite3.Connection | None = None
    ) -> dict[str, Any]:
        row = {
            "id": new_id("rs"),
            "name": document["name"],
            "planner_kind": document["provenance"]["planner_kind"],
            "document": _dumps(document),
            "job_id": job_id,
            "created_at": utc_now(),
        }
        sql = (
            "INSERT INTO rules (id, name, planner_kind, document, job_id, created_at) "
            "VALUES (:id, :name, :planner_kind, :document, :job_id, :created_at)"
        )
        if db is not None:
            db.execute(sql, row)
        else:
            with self.transaction() as tx:
                tx.execute(sql, row)
        return row

    def rule_set(self, rules_id: str) -> dict[str, Any] | None:
        return self._one(
            "SELECT id, name, planner_kind, document, job_id, created_at FROM rules WHERE id = ?", (rules_id,)
        )

    def rule_sets(self, limit: int, cursor: str | None) -> Page:
        return self._page("rules", "id, name, planner_kind, job_id, created_at", "", (), limit, cursor)

    def rename_rules(self, rules_id: str, name: str) -> dict[str, Any] | None:
        """Give a rule set a new name, in its list entry and its document alike; None if missing."""
        with self.transaction() as db:
            row = db.execute("SELECT document FROM rules WHERE id = ?", (rules_id,)).fetchone()
            if row is None:
                return None
            document = {**json.loads(row["document"]), "name": name}
            db.execute(
                "UPDATE rules SET name = ?, document = ? WHERE id = ?", (name, _dumps(document), rules_id)
            )
        return self.rule_set(rules_id)

    def delete_rules(self, rules_id: str) -> bool:
        with self.transaction() as db:
            return db.execute("DELETE FROM rules WHERE id = ?", (rules_id,)).rowcount > 0

    # ---- runs -------------------------------------------------------------------------------------
    def insert_run(self, fields: dict[str, Any], db: sqlite3.Connection | None = None) -> dict[str, Any]:
        row = {"id": new_id("r"), "status": "queued", "created_at": utc_now(), **fields}
        sql = (
            "INSERT INTO runs (id, mission_id, mission_name, mission, planner, seed, rules_id, rules, "
            "status, created_at) VALUES (:id, :mission_id, :mission_name, :mission, :planner, :seed, "
            ":rules_id, :rules, :status, :created_at)"
        )
        if db is not None:
            db.execute(sql, row)
        else:
            with self.transaction() as tx:
                tx.execute(sql, row)
        return row

    _RUN_COLUMNS = (
        "id, mission_id, mission_name, planner, seed, rules_id, status, metrics, summary, error, "
        "created_at, started_at, finished_at"
    )

    def run(self, run_id: str) -> dict[str, Any] | None:
        return self._one(f"SELECT {self._RUN_COLUMNS} FROM runs WHERE id = ?", (run_id,))

    def run_work(self, run_id: str) -> dict[str, Any] | None:
        """What a worker needs to fly a run: the mission snapshot, planner, seed and rules."""
        return self._one("SELECT id, mission, planner, seed, rules, status FROM runs WHERE id = ?", (run_id,))

    def runs(self, limit: int, cursor: str | None, mission_id: str | None = None) -> Page:
        where, args = ("", ()) if mission_id is None else (" AND mission_id = ?", (mission_id,))
        return self._page("runs", self._RUN_COLUMNS, where, args, limit, cursor)

    def run_trajectory(self, run_id: str) -> bytes | None:
        with self._lock:
            row = self._db.execute("SELECT trajectory FROM runs WHERE id = ?", (run_id,)).fetchone()
        return None if row is None else row["trajectory"]

    def run_replay(self, run_id: str) -> tuple[bytes, bytes, str] | None:
        """Trajectory, replay and mission snapshot of a succeeded run (None otherwise)."""
        with self._lock:
            row = self._db.execute(
                "SELECT trajectory, replay, mission FROM runs WHERE id = ? AND status = 'succeeded'",
                (run_id,),
            ).fetchone()
        if row is None or row["trajectory"] is None or row["replay"] is None:
            return None
        return row["trajectory"], row["replay"], row["mission"]

    def start_run(self, run_id: str) -> bool:
        with self.transaction() as db:
            return (
                db.execute(
                    "UPDATE runs SET status = 'running', started_at = ? WHERE id = ? AND status = 'queued'",
                    (utc_now(), run_id),
                ).rowcount
                > 0
            )

    def finish_run(
        self,
        run_id: str,
        status: Status,
        *,
        metrics: dict[str, Any] | None = None,
        summary: dict[str, Any] | None = None,
        trajectory: bytes | None = None,
        replay: bytes | None = None,
        error: str | None = None,
        mission: str | None = None,
    ) -> bool:
        """Record a run's outcome (``mission``: the mission it flew, if not the one it was given: a
        live run's with the operator's changes), unless it was cancelled meanwhile (then False)."""
        with self.transaction() as db:
            return (
                db.execute(
                    "UPDATE runs SET status = ?, metrics = ?, summary = ?, trajectory = ?, replay = ?, "
                    "error = ?, finished_at = ?, mission = COALESCE(?, mission) "
                    "WHERE id = ? AND status IN ('queued', 'running')",
                    (
                        status,
                        None if metrics is None else _dumps(metrics),
                        None if summary is None else _dumps(summary),
                        trajectory,
                        replay,
                        error,
                        utc_now(),
                        mission,
                        run_id,
                    ),
                ).rowcount
                > 0
            )

    def delete_run(self, run_id: str) -> Literal["deleted", "missing", "active"]:
        with self.transaction() as db:
            row = db.execute("SELECT status FROM runs WHERE id = ?", (run_id,)).fetchone()
            if row is None:
                return "missing"
            if row["status"] in ACTIVE_STATUSES:
                return "active"
            db.execute("DELETE FROM runs WHERE id = ?", (run_id,))
        return "deleted"

    def cancel_run(self, run_id: str) -> Literal["cancelled", "missing", "finished"]:
        with self.transaction() as db:
            row = db.execute("SELECT status FROM runs WHERE id = ?", (run_id,)).fetchone()
            if row is None:
                return "missing"
            if row["status"] not in ACTIVE_STATUSES:
                return "finished"
            db.execute(
                "UPDATE runs SET status = 'cancelled', finished_at = ? WHERE id = ?", (utc_now(), run_id)
            )
        return "cancelled"

    def purge_finished(self, finished_before: str) -> tuple[int, int]:
        """Delete the runs and jobs that ended before ``finished_before`` (ISO 8601 UTC, as
        ``utc_now``): ``(runs, jobs)`` deleted. Queued, running and interrupted work is kept."""
        kept = ("queued", "running", "interrupted")
        with self.transaction() as db:
            runs = db.execute("DELETE FROM runs WHERE status NOT IN (?, ?, ?) AND finished_at < ?",
                              (*kept, finished_before)).rowcount
            jobs = db.execute("DELETE FROM jobs WHERE status NOT IN (?, ?, ?) AND finished_at < ?",
                              (*kept, finished_before)).rowcount
        return runs, jobs

    # ---- jobs -------------------------------------------------------------------------------------
    def insert_job(
        self,
        kind: str,
        request: dict[str, Any],
        progress: dict[str, Any],
        request_sha256: str,
        idempotency_key: str | None,
        title: str = "",
        checkpoint: bytes | None = None,
    ) -> tuple[dict[str, Any], bool]:
        """A new queued job, or (with an idempotency key seen before) the job made then and False;
        ``checkpoint``: where it starts from (an experiment with pieces taken from another)."""
        now = utc_now()
        row = {
            "id": new_id("j"),
            "kind": kind,
            "title": title,
            "request": _dumps(request),
            "status": "queued",
            "progress": _dumps(progress),
            "request_sha256": request_sha256,
            "idempotency_key": idempotency_key,
            "checkpoint": checkpoint,
            "created_at": now,
            "updated_at": now,
        }
        with self.transaction() as db:
            if idempotency_key is not None:
                seen = db.execute(
                    "SELECT id FROM jobs WHERE idempotency_key = ?", (idempotency_key,)
                ).fetchone()
                if seen is not None:
                    existing = self.job(seen["id"])
                    assert existing is not None
                    return existing, False
            db.execute(
                "INSERT INTO jobs (id, kind, title, request, status, progress, request_sha256, "
                "idempotency_key, checkpoint, created_at, updated_at) VALUES (:id, :kind, :title, "
                ":request, :status, :progress, :request_sha256, :idempotency_key, :checkpoint, :created_at, "
                ":updated_at)",
                row,
            )
        job = self.job(str(row["id"]))
        assert job is not None
        return job, True

    def job_by_idempotency_key(self, key: str) -> dict[str, Any] | None:
        return self._one(f"SELECT {self._JOB_COLUMNS} FROM jobs WHERE idempotency_key = ?", (key,))

    _JOB_COLUMNS = (
        "id, kind, title, status, progress, result, error, request_sha256, version, "
        "created_at, started_at, finished_at, updated_at"
    )

    def job(self, job_id: str) -> dict[str, Any] | None:
        return self._one(f"SELECT {self._JOB_COLUMNS} FROM jobs WHERE id = ?", (job_id,))

    def job_work(self, job_id: str) -> dict[str, Any] | None:
        """A job's request and last checkpoint (what the runner needs to go on)."""
        return self._one(
            "SELECT id, kind, request, status, progress, checkpoint FROM jobs WHERE id = ?",
            (job_id,),
        )

    def jobs(self, limit: int, cursor: str | None, status: str | None = None) -> Page:
        where, args = ("", ()) if status is None else (" AND status = ?", (status,))
        return self._page("jobs", self._JOB_COLUMNS, where, args, limit, cursor)

    def start_job(self, job_id: str) -> bool:
        now = utc_now()
        with self.transaction() as db:
            return (
                db.execute(
                    "UPDATE jobs SET status = 'running', started_at = COALESCE(started_at, ?), "
                    "updated_at = ?, version = version + 1 WHERE id = ? AND status = 'queued'",
                    (now, now, job_id),
                ).rowcount
                > 0
            )

    def save_checkpoint(self, job_id: str, progress: dict[str, Any], checkpoint: bytes) -> bool:
        """Progress and checkpoint of a chunk, atomically; False if the job is no longer running."""
        with self.transaction() as db:
            return (
                db.execute(
                    "UPDATE jobs SET progress = ?, checkpoint = ?, updated_at = ?, version = version + 1 "
                    "WHERE id = ? AND status = 'running'",
                    (_dumps(progress), checkpoint, utc_now(), job_id),
                ).rowcount
                > 0
            )

    def finish_job(
        self,
        job_id: str,
        status: Status,
        *,
        progress: dict[str, Any] | None = None,
        result: dict[str, Any] | None = None,
        error: str | None = None,
        rules_document: dict[str, Any] | None = None,
    ) -> bool:
        """A job's outcome (and the rule set it made), in one transaction, unless it is already over."""
        now = utc_now()
        with self.transaction() as db:
            row = db.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None or row["status"] in TERMINAL_STATUSES:
                return False
            if rules_document is not None and result is not None:
                result = {**result, "rules_id": self.insert_rules(rules_document, job_id, db)["id"]}
            sets = ["status = ?", "finished_at = ?", "updated_at = ?", "version = version + 1"]
            args: list[Any] = [status, now, now]
            for column, value in (("progress", progress), ("result", result)):
                if value is not None:
                    sets.append(f"{column} = ?")
                    args.append(_dumps(value))
            if error is not None:
                sets.append("error = ?")
                args.append(error)
            db.execute(f"UPDATE jobs SET {', '.join(sets)} WHERE id = ?", (*args, job_id))
        return True

    def sweep_seed_run(
        self, job_id: str, mission: int, planner: str, seed: int, fields: dict[str, Any]
    ) -> tuple[dict[str, Any], bool] | None:
        """The run of one seed of a finished sweep: the one made before (and False), or a new queued
        run of ``fields`` whose id the sweep's result then names (and True), in one transaction. None
        when the job's result has no such entry."""
        with self.transaction() as db:
            row = db.execute("SELECT result FROM jobs WHERE id = ?", (job_id,)).fetchone()
            result = None if row is None or row["result"] is None else json.loads(row["result"])
            entry = _sweep_entry(result, mission, planner, seed)
            if result is None or entry is None:
                return None
            if entry["run_id"] is not None:
                made = db.execute(f"SELECT {self._RUN_COLUMNS} FROM runs WHERE id = ?", (entry["run_id"],))
                existing = made.fetchone()
                if existing is not None:
                    return self._row(existing), False
            run = self.insert_run(fields, db)
            entry["run_id"] = run["id"]
            db.execute("UPDATE jobs SET result = ?, updated_at = ?, version = version + 1 WHERE id = ?",
                       (_dumps(result), utc_now(), job_id))
        stored = self.run(run["id"])
        assert stored is not None
        return stored, True

    def cancel_job(self, job_id: str) -> Literal["cancelled", "missing", "finished"]:
        """Cancel a queued, running or interrupted job: it is over at once, its worker stops after
        the chunk in hand (whose result is dropped)."""
        with self.transaction() as db:
            row = db.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None:
                return "missing"
            if row["status"] in TERMINAL_STATUSES:
                return "finished"
            now = utc_now()
            db.execute(
                "UPDATE jobs SET status = 'cancelled', finished_at = ?, "
                "updated_at = ?, version = version + 1 WHERE id = ?",
                (now, now, job_id),
            )
        return "cancelled"

    def resume_job(self, job_id: str) -> Literal["queued", "missing", "not_interrupted"]:
        with self.transaction() as db:
            row = db.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None:
                return "missing"
            if row["status"] != "interrupted":
                return "not_interrupted"
            db.execute(
                "UPDATE jobs SET status = 'queued', finished_at = NULL, updated_at = ?, "
                "version = version + 1 WHERE id = ?",
                (utc_now(), job_id),
            )
        return "queued"

    def delete_job(self, job_id: str) -> Literal["deleted", "missing", "active"]:
        with self.transaction() as db:
            row = db.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None:
                return "missing"
            if row["status"] in ACTIVE_STATUSES:
                return "active"
            db.execute("DELETE FROM jobs WHERE id = ?", (job_id,))
        return "deleted"

    # ---- the runner's view ------------------------------------------------------------------------
    def active_count(self) -> int:
        with self._lock:
            runs = self._db.execute(
                "SELECT COUNT(*) FROM runs WHERE status IN ('queued', 'running')"
            ).fetchone()[0]
            jobs = self._db.execute(
                "SELECT COUNT(*) FROM jobs WHERE status IN ('queued', 'running')"
            ).fetchone()[0]
        return int(runs) + int(jobs)

    def queued(self, limit: int) -> list[tuple[str, str]]:
        """The oldest queued work items as ``(table, id)``, runs and jobs in submission order."""
        with self._lock:
            rows = self._db.execute(
                "SELECT 'runs' AS t, id, created_at FROM runs WHERE status = 'queued' UNION ALL "
                "SELECT 'jobs' AS t, id, created_at FROM jobs WHERE status = 'queued' "
                "ORDER BY created_at LIMIT ?",
                (limit,),
            ).fetchall()
        return [(r["t"], r["id"]) for r in rows]

    def interrupt(self, table: Literal["runs", "jobs"], item_id: str) -> bool:
        """One running run or job did not finish (its worker died): ``interrupted``, as a restart
        leaves it (a job resumes from its last checkpoint). False if it was not running."""
        now = utc_now()
        with self.transaction() as db:
            if table == "runs":
                changed = db.execute("UPDATE runs SET status = 'interrupted', finished_at = ? "
                                     "WHERE id = ? AND status = 'running'", (now, item_id)).rowcount
            else:
                changed = db.execute("UPDATE jobs SET status = 'interrupted', updated_at = ?, "
                                     "version = version + 1 WHERE id = ? AND status = 'running'",
                                     (now, item_id)).rowcount
        return changed > 0

    def mark_interrupted(self) -> tuple[int, int]:
        """After a restart: whatever was running did not finish. Returns (runs, jobs) marked."""
        now = utc_now()
        with self.transaction() as db:
            runs = db.execute(
                "UPDATE runs SET status = 'interrupted', finished_at = ? WHERE status = 'running'", (now,)
            ).rowcount
            jobs = db.execute(
                "UPDATE jobs SET status = 'interrupted', updated_at = ?, version = version + 1 "
                "WHERE status = 'running'",
                (now,),
            ).rowcount
        return runs, jobs
