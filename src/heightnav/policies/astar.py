"""Global planning on the static map: A* with a clearance cost, waypoints, pure pursuit.

The grid is rasterized from the map's rectangles and walls (static obstacles only, as
the paper's global planner): a cell is blocked when its centre is closer than the robot
radius (plus a margin) to an obstacle or wall; a free cell costs
``clearance_weight * max(0, 1 - clearance / clearance_range)`` on top of the step
length, so paths keep away from walls when they can. 8-connected moves; diagonal moves
may not cut blocked corners. The heuristic (octile distance) is admissible.

``astar_cnn`` gets 6 waypoints of the path at the start of an episode; ``drl_vo`` a
pure-pursuit sub-goal on it every step; ``astar`` is a planner that tracks the path with
pure pursuit (static obstacles only: it ignores humans).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from ..sim.geometry import obstacle_distance, wall_distance
from ..sim.wrappers import ObservationWrapper
from .vo_heading import heading_reward


class PathResult(NamedTuple):
    found: bool
    """False when the goal is unreachable (or start/goal blocked); then ``points`` is empty."""
    points: np.ndarray
    """(K, 2) world coordinates from start to goal."""
    cost: float
    """Path cost in the planner's metric (metres, inflated by the clearance cost)."""
    reason: str
    """'' when found, otherwise why not."""


# ------------------------------------------------------------------------ binary heap


@njit(cache=True)
def _push(keys, vals, size, key, val):
    i = size
    keys[i], vals[i] = key, val
    while i > 0:
        parent = (i - 1) // 2
        if keys[parent] <= keys[i]:
            break
        keys[parent], keys[i] = keys[i], keys[parent]
        vals[parent], vals[i] = vals[i], vals[parent]
        i = parent
    return size + 1


@njit(cache=True)
def _pop(keys, vals, size):
    key, val = keys[0], vals[0]
    size -= 1
    keys[0], vals[0] = keys[size], vals[size]
    i = 0
    while True:
        left, right, small = 2 * i + 1, 2 * i + 2, i
        if left < size and keys[left] < keys[small]:
            small = left
        if right < size and keys[right] < keys[small]:
            small = right
        if small == i:
            break
        keys[small], keys[i] = keys[i], keys[small]
        vals[small], vals[i] = vals[i], vals[small]
        i = small
    return key, val, size


# ------------------------------------------------------------------------------- A*


@njit(cache=True)
def astar_grid(cell_cost, start_r, start_c, goal_r, goal_c, use_heuristic=True):
    """Cheapest 8-connected path on a grid. Moving into cell q costs
    step_length * (1 + cell_cost[q]) (step length 1 or sqrt 2); inf cells are blocked.

    Returns (cost, path as (K, 2) int rows/cols); cost = inf and an empty path when no
    path exists. ``use_heuristic=False`` is plain Dijkstra.
    """
    rows, cols = cell_cost.shape
    empty = np.zeros((0, 2), np.int64)
    if not (0 <= start_r < rows and 0 <= start_c < cols and 0 <= goal_r < rows
            and 0 <= goal_c < cols):
        return np.inf, empty
    if not (np.isfinite(cell_cost[start_r, start_c]) and np.isfinite(cell_cost[goal_r, goal_c])):
        return np.inf, empty
    n = rows * cols
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    closed = np.zeros(n, np.bool_)
    cap = 8 * n + 8
    keys = np.empty(cap)
    vals = np.empty(cap, np.int64)
    start, goal = start_r * cols + start_c, goal_r * cols + goal_c
    g[start] = 0.0
    size = _push(keys, vals, 0, 0.0, start)
    sqrt2 = math.sqrt(2.0)
    while size > 0:
        _, cur, size = _pop(keys, vals, size)
        if closed[cur]:
            continue
        closed[cur] = True
        if cur == goal:
            break
        r, c = cur // cols, cur % cols
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == 0 and dc == 0:
                    continue
                nr, nc = r + dr, c + dc
                if nr < 0 or nr >= rows or nc < 0 or nc >= cols:
                    continue
                if not np.isfinite(cell_cost[nr, nc]):
                    continue
                if dr != 0 and dc != 0 and (not np.isfinite(cell_cost[r, nc])
                                            or not np.isfinite(cell_cost[nr, c])):
                    continue  # no corner cutting
                step = sqrt2 if dr != 0 and dc != 0 else 1.0
                nxt = nr * cols + nc
                cand = g[cur] + step * (1.0 + cell_cost[nr, nc])
                if cand < g[nxt]:
                    g[nxt] = cand
                    parent[nxt] = cur
                    h = 0.0
                    if use_heuristic:
                        ar, ac = abs(goal_r - nr), abs(goal_c - nc)
                        h = max(ar, ac) + (sqrt2 - 1.0) * min(ar, ac)
                    size = _push(keys, vals, size, cand + h, nxt)
    if not np.isfinite(g[goal]):
        return np.inf, empty
    length = 1
    node = goal
    while node != start:
        node = parent[node]
        length += 1
    path = np.empty((length, 2), np.int64)
    node = goal
    for i in range(length - 1, -1, -1):
        path[i, 0], path[i, 1] = node // cols, node % cols
        node = parent[node]
    return g[goal], path


@njit(cache=True)
def clearance_grid(rects, n_rects, half, resolution):
    """Distance from each cell centre to the nearest obstacle or wall (m); cell (r, c)
    has centre (-half + (c + 0.5) res, -half + (r + 0.5) res)."""
    cells = int(math.ceil(2 * half / resolution))
    out = np.empty((cells, cells))
    for r in range(cells):
        y = -half + (r + 0.5) * resolution
        for c in range(cells):
            x = -half + (c + 0.5) * resolution
            out[r, c] = min(wall_distance(x, y, half), obstacle_distance(x, y, rects, n_rects))
    return out


class GridPlanner:
    """A* on the static map of one env."""

    def __init__(self, half: float, robot_radius: float, resolution: float = 0.1,
                 margin: float = 0.05, clearance_weight: float = 2.0,
                 clearance_range: float = 1.0) -> None:
        if resolution <= 0:
            raise ValueError(f"resolution={resolution}: must be > 0")
        self.half = float(half)
        self.resolution = float(resolution)
        self.block_dist = float(robot_radius + margin)
        self.clearance_weight = float(clearance_weight)
        self.clearance_range = float(clearance_range)

    def cell_cost(self, rects: np.ndarray, n_rects: int) -> np.ndarray:
        clear = clearance_grid(rects, np.int64(n_rects), self.half, self.resolution)
        cost = self.clearance_weight * np.clip(1.0 - clear / self.clearance_range, 0.0, None)
        cost[clear < self.block_dist] = np.inf
        return cost

    def to_cell(self, x: float, y: float) -> tuple[int, int]:
        return (int(math.floor((y + self.half) / self.resolution)),
                int(math.floor((x + self.half) / self.resolution)))

    def to_world(self, cells: np.ndarray) -> np.ndarray:
        return np.stack([-self.half + (cells[:, 1] + 0.5) * self.resolution,
                         -self.half + (cells[:, 0] + 0.5) * self.resolution], axis=1)

    def plan(self, rects: np.ndarray, n_rects: int, start: tuple[float, float],
             goal: tuple[float, float], cost: np.ndarray | None = None) -> PathResult:
        cost = self.cell_cost(rects, n_rects) if cost is None else cost
        sr, sc = self.to_cell(*start)
        gr, gc = self.to_cell(*goal)
        n = cost.shape[0]
        for name, (r, c) in (("start", (sr, sc)), ("goal", (gr, gc))):
            if not (0 <= r < n and 0 <= c < n):
                return PathResult(False, np.zeros((0, 2)), math.inf, f"{name} outside the map")
            if not np.isfinite(cost[r, c]):
                return PathResult(False, np.zeros((0, 2)), math.inf,
                                  f"{name} too close to an obstacle")
        total, cells = astar_grid(cost, sr, sc, gr, gc)
        if not np.isfinite(total):
            return PathResult(False, np.zeros((0, 2)), math.inf, "no path")
        points = self.to_world(cells)
        points[0] = start
        points[-1] = goal
        return PathResult(True, points, float(total) * self.resolution, "")


def waypoints(points: np.ndarray, count: int = 6) -> np.ndarray:
    """``count`` points equally spaced by arc length along a path, the last at its end
    (a path of one point repeats it)."""
    if len(points) == 0:
        raise ValueError("waypoints of an empty path")
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    if arc[-1] <= 0:
        return np.repeat(points[-1:], count, axis=0)
    targets = arc[-1] * np.arange(1, count + 1) / count
    return np.stack([np.interp(targets, arc, points[:, 0]),
                     np.interp(targets, arc, points[:, 1])], axis=1)


def pure_pursuit_subgoal(points: np.ndarray, position: np.ndarray, lookahead: float) -> np.ndarray:
    """The path point ``lookahead`` metres ahead (along the path) of the path point
    closest to ``position``; the path's end when less is left."""
    if len(points) == 0:
        raise ValueError("pure pursuit on an empty path")
    d = np.linalg.norm(points - position, axis=1)
    i = int(np.argmin(d))
    seg = np.linalg.norm(np.diff(points[i:], axis=0), axis=1)
    arc = np.cumsum(seg)
    j = int(np.searchsorted(arc, lookahead))
    return points[min(i + j + 1, len(points) - 1)].copy()


class AStarPurePursuit:
    """Follow the A* path of the static map with pure pursuit (a model-based baseline
    that ignores humans; also the provider of ``waypoints`` / ``subgoal`` inputs)."""

    def __init__(self, env: Any, lookahead: float = 0.8, resolution: float = 0.1,
                 clearance_weight: float = 2.0, turn_time: float = 0.5) -> None:
        world = env.world
        robot = world.robot
        self.env = env
        self.grid = GridPlanner(world.arena_half, robot.radius, resolution,
                                clearance_weight=clearance_weight)
        self.lookahead = float(lookahead)
        self.turn_time = float(turn_time)
        self.v_max, self.w_max = robot.max_speed, robot.max_rotation
        self.dv, self.dw = robot.delta_speed, robot.delta_rotation
        self._paths: dict[int, tuple[tuple, np.ndarray]] = {}

    def bind(self, env: Any) -> None:
        self.env = env
        self._paths.clear()

    def episode_key(self, b: int) -> tuple[int, float, float]:
        """What tells env b's episodes apart: its seed and the robot's goal."""
        s = self.env.state
        return int(s.seed[b]), float(s.goal[b, -1, 0]), float(s.goal[b, -1, 1])

    def path(self, b: int) -> np.ndarray:
        """The current episode's path of env b (planned once per episode)."""
        s = self.env.state
        key = self.episode_key(b)
        cached = self._paths.get(b)
        if cached is None or cached[0] != key:
            robot = s.pos[b, -1]
            goal = s.goal[b, -1]
            res = self.grid.plan(s.map_rects[b], int(s.n_map_rects[b]), tuple(robot),
                                 tuple(goal))
            pts = res.points if res.found else np.stack([robot, goal])
            self._paths[b] = (key, pts)
        return self._paths[b][1]

    def cached_path(self, b: int) -> np.ndarray | None:
        """The path last planned for env b (None before the first), without replanning."""
        cached = self._paths.get(b)
        return None if cached is None else cached[1]

    def waypoints(self, count: int = 6) -> np.ndarray:
        return np.stack([waypoints(self.path(b), count) for b in range(self.env.num_envs)])

    def subgoals(self) -> np.ndarray:
        s = self.env.state
        return np.stack([pure_pursuit_subgoal(self.path(b), s.pos[b, -1], self.lookahead)
                         for b in range(self.env.num_envs)])

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        from ..sim.actions import nearest_actions
        from .planners import holonomic_to_unicycle

        robot = obs["robot"].astype(np.float64)
        sub = self.subgoals()
        d = sub - robot[:, :2]
        dist = np.linalg.norm(d, axis=1, keepdims=True)
        goal_dist = np.linalg.norm(robot[:, 2:4] - robot[:, :2], axis=1, keepdims=True)
        speed = np.minimum(self.v_max, goal_dist)  # slow on the last metre
        u = d / np.maximum(dist, 1e-9) * speed
        v_des, w_des = holonomic_to_unicycle(u[:, 0].copy(), u[:, 1].copy(), robot[:, 4].copy(),
                                             self.v_max, self.w_max, self.turn_time, False)
        return nearest_actions(v_des, w_des, robot[:, 5].copy(), robot[:, 6].copy(), self.dv,
                            self.dw, self.v_max, self.w_max)


PLANNER_KEYS = ("waypoints", "subgoal")
PLANNER_SHAPES = {"waypoints": ((6, 2), np.float32), "subgoal": ((2,), np.float32)}


class PlannerInputs:
    """Adds the planner-made observation keys a network needs (``waypoints``: 6 A*
    waypoints of the episode, (B, 6, 2); ``subgoal``: the pure-pursuit point, (B, 2);
    world coordinates) to the simulator's observation dict.

    Call it on the observation of ``reset``; after ``step`` call :meth:`after_step`,
    which also fills ``info["final_obs"]`` of the episodes that just ended from *their*
    path (the env's state already holds the next episode's: the truncation bootstrap
    must not value an ending episode with the next one's sub-goal).
    """

    shapes = PLANNER_SHAPES

    def __init__(self, env: Any, keys: tuple[str, ...], lookahead: float = 0.8) -> None:
        self.keys = tuple(k for k in keys if k in PLANNER_KEYS)
        self.follower = AStarPurePursuit(env, lookahead=lookahead) if self.keys else None
        # reward.waypoint_reward: the authors' A*+CNN bonus for each waypoint reached
        self.waypoint_reward = (float(env.cfg.reward.waypoint_reward)
                                if "waypoints" in self.keys else 0.0)
        # reward.vo_heading_reward: DRL-VO's reward for facing the free direction
        self.heading_reward = (float(env.cfg.reward.vo_heading_reward)
                               if "subgoal" in self.keys else 0.0)
        self._shown: np.ndarray | None = None  # the waypoints each env's episode shows
        self._episode: list[tuple] = []  # each env's episode (AStarPurePursuit.episode_key)
        self._visited: np.ndarray | None = None

    def bind(self, env: Any) -> None:
        if self.follower is not None:
            self.follower.bind(env)

    def __call__(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        if self.follower is None:
            return obs
        if "waypoints" in self.keys:
            obs["waypoints"] = self.follower.waypoints(6).astype(np.float32)
            if self.waypoint_reward:
                self._new_episodes(obs["waypoints"])
        if "subgoal" in self.keys:
            obs["subgoal"] = self.follower.subgoals().astype(np.float32)
        return obs

    def _new_episodes(self, shown: np.ndarray) -> None:
        """Forget the visited waypoints of every env whose episode changed."""
        episode = [self.follower.episode_key(b) for b in range(shown.shape[0])]
        if len(episode) != len(self._episode):
            self._visited = np.zeros(shown.shape[:2], bool)
        else:
            self._visited[[a != b for a, b in zip(episode, self._episode, strict=True)]] = False
        self._episode, self._shown = episode, shown.copy()

    def _waypoint_bonus(self, robot: np.ndarray) -> np.ndarray:
        """The step's waypoint reward per env from the robot states (B, 7) the step ended
        in (an ended episode's own final state), marking the reached waypoints visited."""
        pos, goal = robot[:, None, :2], robot[:, None, 2:4]
        reach = 2.0 * self.follower.env.cfg.robot.radius
        arrived = ((np.linalg.norm(self._shown - pos, axis=-1) < reach)
                   & (np.linalg.norm(self._shown - goal, axis=-1)
                      < np.linalg.norm(goal - pos, axis=-1)))
        new = arrived & ~self._visited
        self._visited |= new
        return np.where(new.any(1), self.waypoint_reward, 0.0)

    def after_step(self, obs: dict[str, np.ndarray], info: dict[str, Any]
                   ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The inputs for a step's observation and for its ``info["final_obs"]``."""
        if self.follower is None:
            return obs, info
        final = info.get("final_obs")
        ended = np.flatnonzero(info["done"]) if final is not None else np.zeros(0, int)
        if self.waypoint_reward and self._shown is not None:
            robot = np.array(obs["robot"], np.float64)
            if len(ended):
                robot[ended] = final["robot"][ended]  # where the ending episodes ended
            info["planner_reward"] = self._waypoint_bonus(robot)
        # paths planned for the episodes that just ended, before the new ones replace them
        ending = {int(b): self.follower.cached_path(int(b)) for b in ended}
        obs = self(obs)
        if final is not None:
            for k in self.keys:
                final[k] = obs[k].copy()
            for b, path in ending.items():
                if path is None:
                    continue
                if "waypoints" in self.keys:
                    final["waypoints"][b] = waypoints(path, 6)
                if "subgoal" in self.keys:
                    pos = final["robot"][b, :2].astype(np.float64)
                    final["subgoal"][b] = pure_pursuit_subgoal(path, pos,
                                                               self.follower.lookahead)
        if self.heading_reward:
            bonus = self._heading_bonus(obs, final, ended)
            info["planner_reward"] = info.get("planner_reward", 0.0) + bonus
        return obs, info

    def _heading_bonus(self, obs: dict[str, np.ndarray], final: dict[str, np.ndarray] | None,
                       ended: np.ndarray) -> np.ndarray:
        """The step's DRL-VO heading reward per env, from the state the step ended in (an
        ended episode's own final observation and sub-goal)."""
        keys = ("robot", "humans", "human_mask", "subgoal")
        at = {k: obs[k] for k in keys}
        if len(ended):  # copies, with the ended rows from their own final observation
            at = {k: v.copy() for k, v in at.items()}
            for k in keys:
                at[k][ended] = final[k][ended]
        return heading_reward(at["robot"], at["humans"], at["human_mask"], at["subgoal"],
                              self.follower.env.cfg.robot.radius, self.heading_reward)

    @classmethod
    def for_policy(cls, env: Any, policy: Any) -> PlannerInputs:
        """The inputs ``policy`` reads (its ``obs_keys``), at its ``subgoal_lookahead``
        (0.8 m, DRL-VO's, for networks without one)."""
        return cls(env, tuple(getattr(policy, "obs_keys", ())),
                   getattr(policy, "subgoal_lookahead", 0.0) or 0.8)


class PlannerObservations(ObservationWrapper):
    """A :class:`~heightnav.sim.env.BatchedNavEnv` whose observations carry the planner
    inputs a policy reads (:class:`~heightnav.sim.wrappers.ObservationWrapper` with
    :class:`PlannerInputs`): the ``final_obs`` of ended episodes carries each ending
    episode's own (see :meth:`PlannerInputs.after_step`)."""

    def __init__(self, env: Any, keys: tuple[str, ...] = (), lookahead: float = 0.8,
                 inputs: PlannerInputs | None = None) -> None:
        super().__init__(env, inputs if inputs is not None
                         else PlannerInputs(env, keys, lookahead))

    @classmethod
    def for_policy(cls, env: Any, policy: Any) -> PlannerObservations:
        """The wrapper with the inputs ``policy`` reads (none for planners)."""
        return cls(env, inputs=PlannerInputs.for_policy(env, policy))
