"""The fitness the rule optimisers minimise, frozen here (and in docs) before any tuning
(Doitsidis et al. 2009: the fitness formula decides the result).

Per episode, from the run's ground-truth metrics (``planner.run_metrics``):

- wall following: ``rmse + 50 collisions + 20 [goal not reached] + 5 slowness
  + 0.2 heading_rate_rms_dps`` (wall-distance RMSE in m; an episode that never sensed the wall
  scores its RMSE as 20 m; ``slowness = max(0, 1 - (path_length / duration) / cruise)``, so that a
  run cut short for training, which cannot reach the goal, still pays for crawling);
- target following: ``rmse + 10 (1 - band_frac) + 20 track_losses + 50 collisions`` (range RMSE
  in m, 20 m if the target was never acquired);
- route tasks: ``0.01 path_length_m + 50 collisions + 20 [goal not reached] + 5 slowness``.

Speed matched (issue 26; what the optimisers use): on every task kind, an episode whose mean ground
speed is more than ``SPEED_TOLERANCE`` (5 %) off the speed the mission asks for, slower or faster,
pays ``SPEED_MATCH_WEIGHT`` (50) per unit of the mismatch beyond that:
``50 max(0, |mean_speed / asked_speed - 1| - 0.05)`` (10 % off costs 2.5, more than any accuracy a
rule set could buy with it), in place of the slowness term. The asked speed is what the mission's
executive commands with no rule scaling it: the ``carrot`` planner's mean ground speed on the same
episode (the same seed: its cruise speed, corner and wall-end caps, a target's range law). Held to
it, a rule set can neither buy accuracy with slowness nor fitness with haste (with only a
one-sided penalty, beside the slowness term's pull towards cruise, the rules trained on a bend flew
15-18 % faster than every baseline on the canals they were evaluated on, and less accurately).
Reports flag pairs whose mean speeds differ by the same 5 %.

Clearance (an option, off by default, so the paper's fitness above stands as frozen): with a
margin ``m``, an episode whose hull came nearer than ``m`` beyond the safety radius to a wall or an
obstacle pays ``CLEARANCE_WEIGHT`` (10) per metre short: ``10 max(0, r_safety + m - min_clearance)``.
A contact is all or nothing, and a candidate flown on one seed that happens to pass a boat by a
hand's breadth pays nothing for it; the margin makes the near miss cost too (docs/experiments.md,
"Obstacles": rules tuned without it passed the training canal's boats closer than the hand-written
rules and touched boats elsewhere). Measured there, a 1 m margin cut the tuned rules' contacts on a
development canal from 21 to 14 of 200 only; the ``cautious`` tuning scope kept them off
(``planner.rule_encoding.RuleEncoding.for_scope``).

A candidate's fitness is the mean over the seeds it is flown on (common random numbers: every
candidate of a run meets the same seeds).
"""

from __future__ import annotations

from typing import Any

from planner.tasks import TargetFollowingTask, Task, WallFollowingTask

__all__ = ["episode_fitness", "speed_mismatch", "clearance_shortfall", "SPEED_TOLERANCE",
           "SPEED_MATCH_WEIGHT", "CLEARANCE_WEIGHT"]

COLLISION_PENALTY = 50.0
MISSED_GOAL_PENALTY = 20.0
NO_SIGNAL_ERROR_M = 20.0
SLOWNESS_WEIGHT = 5.0
SPEED_TOLERANCE = 0.05  # as the comparisons' speed flag (server.analysis.comparison.SPEED_MISMATCH)
SPEED_MATCH_WEIGHT = 50.0
CLEARANCE_WEIGHT = 10.0  # per metre the hull came nearer than the margin (the clearance option)


def _value(metrics: dict[str, Any], key: str, missing: float) -> float:
    value = metrics.get(key)
    return float(value) if value is not None else missing


def speed_mismatch(mean_speed_mps: float | None, asked_speed_mps: float | None) -> float:
    """How far the episode's mean ground speed was off the asked speed beyond ``SPEED_TOLERANCE``,
    slower or faster, as a share of it (0 within the tolerance; 1 with no speed where one was asked)."""
    if asked_speed_mps is None or asked_speed_mps <= 0.0:
        return 0.0
    if mean_speed_mps is None:
        return 1.0
    return max(0.0, abs(float(mean_speed_mps) / asked_speed_mps - 1.0) - SPEED_TOLERANCE)


def clearance_shortfall(min_clearance_m: float | None, safety_radius_m: float, margin_m: float) -> float:
    """How much nearer than ``margin_m`` beyond the safety radius the hull came to a wall or an
    obstacle, m (0 with no clearance measured: nothing in the world)."""
    if min_clearance_m is None:
        return 0.0
    return max(0.0, safety_radius_m + margin_m - float(min_clearance_m))


def episode_fitness(task: Task, metrics: dict[str, Any], cruise_speed_mps: float,
                    asked_speed_mps: float | None = None, *,
                    clearance: tuple[float, float] | None = None) -> float:
    """Fitness of one episode (lower is better); see the module docstring for the formulas.
    ``asked_speed_mps``: the speed the mission asks for on this episode (None: the slowness term
    against cruise instead of the speed match); ``clearance``: ``(safety radius, margin)`` in m for
    the clearance term (None: none, the paper's fitness)."""
    if asked_speed_mps is None:
        # the slowness term; none on a target (the range law sets a follower's speed)
        slow = SLOWNESS_WEIGHT * _slowness(metrics, cruise_speed_mps)
        value = _task_fitness(task, metrics, 0.0 if isinstance(task, TargetFollowingTask) else slow)
    else:
        mismatch = speed_mismatch(metrics.get("mean_speed_mps"), asked_speed_mps)
        value = _task_fitness(task, metrics, SPEED_MATCH_WEIGHT * mismatch)
    if clearance is not None:
        value += CLEARANCE_WEIGHT * clearance_shortfall(metrics.get("min_clearance_m"), *clearance)
    return value


def _slowness(metrics: dict[str, Any], cruise_speed_mps: float) -> float:
    duration = max(float(metrics["duration_s"]), 1e-9)
    return max(0.0, 1.0 - float(metrics["path_length_m"]) / duration / cruise_speed_mps)


def _task_fitness(task: Task, metrics: dict[str, Any], speed_term: float) -> float:
    """The task's terms plus ``speed_term`` (the weighted slowness or speed mismatch)."""
    collisions = COLLISION_PENALTY * float(metrics["collisions"])
    missed = 0.0 if metrics["reached_goal"] else MISSED_GOAL_PENALTY
    if isinstance(task, WallFollowingTask):
        return (_value(metrics, "wall_distance_rmse_m", NO_SIGNAL_ERROR_M) + collisions + missed
                + speed_term + 0.2 * float(metrics["heading_rate_rms_dps"]))
    if isinstance(task, TargetFollowingTask):
        return (_value(metrics, "target_distance_rmse_m", NO_SIGNAL_ERROR_M)
                + 10.0 * (1.0 - _value(metrics, "target_band_frac", 0.0))
                + 20.0 * float(metrics["track_losses"] or 0) + collisions + speed_term)
    return 0.01 * float(metrics["path_length_m"]) + collisions + missed + speed_term
