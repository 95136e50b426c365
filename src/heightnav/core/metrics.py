"""Episode metrics: one module for evaluation tables and training logs.

Input: the episode records of :meth:`BatchedNavEnv.episode_record` (one dict per
finished episode). Rates come with Wilson 95% intervals; navigation time and path
length are means over successful episodes (the paper's convention) with standard errors.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

OUTCOME_RATES = {
    "success_rate": ("success",),
    "collision_rate": ("collision_human", "collision_obstacle", "collision_wall"),
    "human_collision_rate": ("collision_human",),
    "obstacle_collision_rate": ("collision_obstacle",),
    "wall_collision_rate": ("collision_wall",),
    "timeout_rate": ("timeout",),
}


AT_FAULT_SPEED = 0.05
"""m/s: a collision with a person is the robot's (``at_fault_collision_rate``) when the
robot moved toward them faster than this at contact (its velocity along the line between
the centres, ``contact_robot_speed``); otherwise it was hit while standing, creeping or
moving away (``hit_collision_rate``). A robot that stands still, moved by wheel noise
alone, had at most 0.015 m/s at 1,610 contacts (docs/metrics.md)."""


def at_fault(record: dict[str, Any]) -> bool | None:
    """Whether an episode's collision with a person was the robot's (see
    :data:`AT_FAULT_SPEED`); None for other outcomes or a record without contact speeds."""
    if record["outcome"] != "collision_human" or "contact_robot_speed" not in record:
        return None
    return float(record["contact_robot_speed"]) > AT_FAULT_SPEED


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95% by default)."""
    if n <= 0:
        return (float("nan"), float("nan"))
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def mean_and_sem(values: list[float]) -> tuple[float, float]:
    """Mean and its standard error (NaN for empty input, 0 error for one value)."""
    n = len(values)
    if n == 0:
        return (float("nan"), float("nan"))
    mean = sum(values) / n
    if n == 1:
        return (mean, 0.0)
    var = sum((v - mean) ** 2 for v in values) / (n - 1)
    return (mean, math.sqrt(var / n))


def summarize(records: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """Aggregate episode records into the benchmark metrics."""
    records = list(records)
    n = len(records)
    out: dict[str, Any] = {"episodes": n}
    for key, outcomes in OUTCOME_RATES.items():
        k = sum(1 for r in records if r["outcome"] in outcomes)
        out[key] = k / n if n else float("nan")
        out[key + "_ci95"] = wilson_interval(k, n)
    # the human collisions split by fault, where the records carry contact speeds
    if n and all("contact_robot_speed" in r for r in records):
        faults = [at_fault(r) for r in records]
        for key, flag in (("at_fault_collision_rate", True), ("hit_collision_rate", False)):
            k = sum(1 for f in faults if f is flag)
            out[key], out[key + "_ci95"] = k / n, wilson_interval(k, n)
    else:
        for key in ("at_fault_collision_rate", "hit_collision_rate"):
            out[key], out[key + "_ci95"] = float("nan"), (float("nan"), float("nan"))
    ok = [r for r in records if r["outcome"] == "success"]
    for key in ("nav_time", "path_length"):
        mean, sem = mean_and_sem([float(r[key]) for r in ok])
        out[key], out[key + "_sem"] = mean, sem
    mean, sem = mean_and_sem([float(r["return"]) for r in records])
    out["mean_return"], out["mean_return_sem"] = mean, sem
    # social and smoothness metrics (all episodes; see docs/metrics.md)
    for key in ("intrusion_ratio", "personal_space_ratio", "mean_jerk", "path_irregularity",
                "reverse_fraction"):
        vals = [float(r[key]) for r in records if key in r]
        out[key], out[key + "_sem"] = mean_and_sem(vals)
    dists = [float(r["min_human_dist"]) for r in records
             if "min_human_dist" in r and math.isfinite(float(r["min_human_dist"]))]
    out["min_human_dist"], out["min_human_dist_sem"] = mean_and_sem(dists)
    spl = [spl_term(r) for r in records if "start_goal_dist" in r or "shortest_path" in r]
    out["spl"], out["spl_sem"] = mean_and_sem(spl)
    out["fallback_episodes"] = fallback_episodes(records)
    return out


SEVERE_FALLBACKS = ("robot_placement_failed", "robot_rule_dropped", "obstacles_dropped",
                    "humans_dropped")
"""World-generation fallbacks after which an episode is not the scenario as written: the
robot's start/goal put on the default line, its crossing rule dropped, obstacles or
humans left out. (A halved obstacle gap or a mirrored human goal is a relaxation of the
same world.)"""


def fallback_episodes(records: Iterable[dict[str, Any]]) -> dict[str, int]:
    """Fallback name -> episodes in which world generation took it (only those taken)."""
    counts: dict[str, int] = {}
    for r in records:
        for name, times in (r.get("fallbacks") or {}).items():
            if times:
                counts[name] = counts.get(name, 0) + 1
    return counts


def spl_term(record: dict[str, Any]) -> float:
    """Success weighted by path length (Anderson et al. 2018) of one episode:
    S * l / max(p, l), l the shortest path (A* on the map when the runner computed it,
    else the straight start-goal distance), p the path driven."""
    if record["outcome"] != "success":
        return 0.0
    shortest = float(record.get("shortest_path", record.get("start_goal_dist", 0.0)))
    driven = float(record["path_length"])
    return shortest / max(driven, shortest, 1e-9)
