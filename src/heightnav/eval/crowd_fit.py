"""Real2sim: the simulated crowd's parameters fitted to recorded pedestrians.

A *window* is one prediction problem: a recorded person at a time ``t0`` with its recorded
position and velocity, its goal (where its recorded track ends) and the next ``H`` steps of
its recorded path, among the other people of the recording replayed as filmed. The
simulator's human model (ORCA or social force, :mod:`heightnav.sim.orca`,
:mod:`heightnav.sim.social_force`, the same kernels an episode steps) walks the person
from that state for ``H`` steps of the simulator's time step; the error is the distance
between simulated and recorded positions (ADE: mean over the steps, FDE: at the last).

Two parts are fitted apart, because an expected displacement error is smallest for a
point prediction and so would shrink any speed distribution to one speed:

* the preferred-speed distribution (uniform on ``humans.pref_speed_min..max``, as the
  simulator draws it) by moments: mean +- sqrt(3) standard deviations of the recorded
  speeds of the moving people (``speed_distribution``);
* the interaction parameters (ORCA: planning radius, time horizon, neighbour distance;
  social force: relaxation time, agent strength, range, anisotropy) by the mean ADE at
  the two horizons, every person walking at its own recorded speed at ``t0``, with
  scipy's bounded Nelder-Mead (scipy comes with the ``[train]`` extra; it is maintained,
  deterministic and needs no gradient; the objective has 3-4 parameters and is not
  smooth).

A model is then evaluated as the simulator would run it: each window at ``QUANTILES``
evenly spaced speeds of its distribution (the error is their mean; common numbers for
every parameter set), or at the person's own speed (``speeds="observed"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..crowds.io import Recording
from ..sim.orca import orca_batch
from ..sim.social_force import social_force_batch

MODELS = ("orca", "social_force")
QUANTILES = 3
"""Preferred speeds per window: the quantiles (k + 0.5) / QUANTILES of the distribution."""
BODY_RADIUS = 0.3
"""The simulator's human body radius (``humans.radius``, the default, kept by a fitted
crowd): the social-force bodies' radius; ORCA's planning radius is fitted apart."""


@dataclass(frozen=True)
class Param:
    """One fitted parameter: its scenario field, default (the shipped value) and bounds."""

    name: str
    field: str
    default: float
    low: float
    high: float


SPEED = [Param("pref_speed_min", "humans.pref_speed_min", 0.4, 0.0, 3.0),
         Param("pref_speed_max", "humans.pref_speed_max", 0.6, 0.0, 3.0)]
"""The preferred-speed distribution (fitted by moments, not by the optimiser)."""
PARAMS: dict[str, list[Param]] = {
    "orca": [
        Param("planning_radius", "humans.radius + humans.safety_margin", 0.4, 0.15, 0.8),
        Param("time_horizon", "humans.time_horizon", 5.0, 0.2, 10.0),
        Param("neighbor_dist", "humans.neighbor_dist", 10.0, 0.5, 15.0)],
    "social_force": [
        Param("relaxation_time", "humans.social_force.relaxation_time", 0.5, 0.05, 5.0),
        Param("agent_strength", "humans.social_force.agent_strength", 7.0, 0.0, 30.0),
        Param("agent_range", "humans.social_force.agent_range", 0.3, 0.05, 2.0),
        Param("anisotropy", "humans.social_force.anisotropy", 0.5, 0.0, 1.0)],
}
"""The interaction parameters each model fits by the optimiser, with the simulator's
defaults (``heightnav.config``)."""
MOVING_SPEED = 0.2
"""Recorded speeds below this (m/s) are people standing: not in the speed distribution
(the simulator's standing people are its static humans)."""


class FitError(ValueError):
    """Input the fit cannot use (no windows, an unknown model or parameter)."""


@dataclass
class Windows:
    """Prediction problems (W windows, H steps, up to N others each)."""

    dt: float
    pos0: np.ndarray  # (W, 2) the person's recorded position at t0
    vel0: np.ndarray  # (W, 2) its recorded velocity at t0
    goal: np.ndarray  # (W, 2) where its recorded track ends
    truth: np.ndarray  # (W, H, 2) its recorded positions at t0 + dt .. t0 + H dt
    others: np.ndarray  # (W, H, N, 2) the others' positions at the step's start
    others_vel: np.ndarray  # (W, H, N, 2) and velocities
    present: np.ndarray  # (W, H, N) bool
    others_goal: np.ndarray  # (W, N, 2) where each other's recorded track ends
    scene: list[str] = field(default_factory=list)  # (W,) the recording of each window

    @property
    def horizon(self) -> int:
        return self.truth.shape[1]

    def __len__(self) -> int:
        return self.pos0.shape[0]

    def select(self, keep: np.ndarray) -> Windows:
        """The windows where ``keep`` (bool or indices)."""
        idx = np.flatnonzero(keep) if np.asarray(keep).dtype == bool else np.asarray(keep)
        return Windows(self.dt, self.pos0[idx], self.vel0[idx], self.goal[idx],
                       self.truth[idx], self.others[idx], self.others_vel[idx],
                       self.present[idx], self.others_goal[idx], [self.scene[i] for i in idx])

    @staticmethod
    def concat(parts: list[Windows]) -> Windows:
        if not parts:
            raise FitError("no windows to join")
        n = max(p.others.shape[2] for p in parts)

        def pad(a, fill=0.0, axis=2):
            width = [(0, 0)] * a.ndim
            width[axis] = (0, n - a.shape[axis])
            return np.pad(a, width, constant_values=fill)

        return Windows(parts[0].dt, np.concatenate([p.pos0 for p in parts]),
                       np.concatenate([p.vel0 for p in parts]),
                       np.concatenate([p.goal for p in parts]),
                       np.concatenate([p.truth for p in parts]),
                       np.concatenate([pad(p.others) for p in parts]),
                       np.concatenate([pad(p.others_vel) for p in parts]),
                       np.concatenate([pad(p.present, False) for p in parts]),
                       np.concatenate([pad(p.others_goal, axis=1) for p in parts]),
                       sum((p.scene for p in parts), []))


def recording_windows(rec: Recording, dt: float, horizon: int, stride: int,
                      max_others: int = 16, max_windows: int | None = None,
                      seed: int = 0) -> Windows:
    """The windows of one recording on a time base of ``dt``: every person's track from
    its second position on, every ``stride`` steps, with ``horizon`` recorded steps ahead.
    Each keeps the ``max_others`` people who come closest to the person in the window;
    ``max_windows`` (optional) keeps that many, drawn without replacement by ``seed``."""
    if horizon < 1 or stride < 1:
        raise FitError(f"horizon {horizon} and stride {stride} must be >= 1 steps")
    tracks = rec.resample(dt)
    if not tracks:
        raise FitError(f"{rec.name}: no tracks")
    t_end = max(t.start + len(t.positions) for t in tracks)
    t_min = min(t.start for t in tracks)
    span = t_end - t_min
    xy = np.full((span, len(tracks), 2), np.nan)
    for k, t in enumerate(tracks):
        xy[t.start - t_min:t.start - t_min + len(t.positions), k] = t.positions
    alive = ~np.isnan(xy[..., 0])
    vel = np.zeros_like(xy)
    vel[1:] = (xy[1:] - xy[:-1]) / dt  # the displacement of the step that led to the row
    first = alive & ~np.vstack([np.zeros((1, len(tracks)), bool), alive[:-1]])
    nxt = np.vstack([vel[1:], np.zeros((1, len(tracks), 2))])
    vel[first] = nxt[first]  # a track's first row: the velocity of its next step
    vel[~alive] = 0.0
    starts = []
    for k, t in enumerate(tracks):
        a = t.start - t_min
        for t0 in range(a + 1, a + len(t.positions) - horizon, stride):
            starts.append((k, t0))
    if not starts:
        raise FitError(f"{rec.name}: no track is {horizon + 2} steps of {dt} s long")
    if max_windows is not None and len(starts) > max_windows:
        pick = np.sort(np.random.default_rng(seed).choice(len(starts), max_windows,
                                                          replace=False))
        starts = [starts[i] for i in pick]
    w = len(starts)
    out = Windows(dt, np.zeros((w, 2)), np.zeros((w, 2)), np.zeros((w, 2)),
                  np.zeros((w, horizon, 2)), np.zeros((w, horizon, max_others, 2)),
                  np.zeros((w, horizon, max_others, 2)),
                  np.zeros((w, horizon, max_others), bool), np.zeros((w, max_others, 2)),
                  [rec.name] * w)
    for i, (k, t0) in enumerate(starts):
        t = tracks[k]
        out.pos0[i], out.vel0[i] = xy[t0, k], vel[t0, k]
        out.goal[i] = t.positions[-1]
        out.truth[i] = xy[t0 + 1:t0 + 1 + horizon, k]
        seg, seg_alive = xy[t0:t0 + horizon], alive[t0:t0 + horizon].copy()
        seg_alive[:, k] = False
        d = np.where(seg_alive, np.linalg.norm(seg - xy[t0:t0 + horizon, k:k + 1], axis=-1),
                     np.inf).min(axis=0)
        near = [j for j in np.argsort(d, kind="stable")[:max_others] if np.isfinite(d[j])]
        m = len(near)
        out.others[i, :, :m] = np.nan_to_num(seg[:, near])
        out.others_vel[i, :, :m] = vel[t0:t0 + horizon][:, near]
        out.present[i, :, :m] = seg_alive[:, near]
        out.others_goal[i, :m] = [tracks[j].positions[-1] for j in near]
    return out


def param_dict(model: str, values: np.ndarray | list[float] | None = None,
               **fixed: float) -> dict[str, float]:
    """A full parameter set of ``model``: the defaults (speeds and interaction), then
    ``values`` in PARAMS order, then ``fixed`` by name."""
    if model not in PARAMS:
        raise FitError(f"crowd model {model!r}: expected one of {', '.join(MODELS)}")
    out = {p.name: p.default for p in SPEED + PARAMS[model]}
    if values is not None:
        out.update(zip([p.name for p in PARAMS[model]], map(float, values), strict=True))
    unknown = set(fixed) - set(out)
    if unknown:
        raise FitError(f"{model}: no parameter {', '.join(sorted(unknown))}")
    out.update(fixed)
    return out


def preferred_speeds(params: dict[str, float], n: int = QUANTILES) -> np.ndarray:
    """The ``n`` quantile speeds of the uniform preferred-speed distribution (> 0)."""
    lo, hi = params["pref_speed_min"], params["pref_speed_max"]
    return np.maximum(lo + (hi - lo) * (np.arange(n) + 0.5) / n, 0.01)


def speed_distribution(win: Windows) -> dict[str, float]:
    """``pref_speed_min`` / ``max`` of the uniform distribution with the mean and standard
    deviation of the moving people's recorded speeds at ``t0`` (the lower end >= 0)."""
    speed = np.linalg.norm(win.vel0, axis=1)
    moving = speed[speed >= MOVING_SPEED]
    if len(moving) < 2:
        raise FitError(f"{len(moving)} windows with a person moving >= {MOVING_SPEED} m/s: "
                       "too few for a speed distribution")
    half = math.sqrt(3.0) * float(moving.std())
    return {"pref_speed_min": max(float(moving.mean()) - half, 0.0),
            "pref_speed_max": float(moving.mean()) + half}


class _SFState(NamedTuple):
    """The fields of ``sim.state.State`` the social-force kernel reads (numba compiles the
    kernel for this tuple as for the simulator's; a window needs no more of a state)."""

    pos: np.ndarray
    vel: np.ndarray
    pref: np.ndarray
    active: np.ndarray
    ignore: np.ndarray
    max_speed: np.ndarray
    compute: np.ndarray
    social_force: np.ndarray
    n_rects: np.ndarray
    rects: np.ndarray


class _SFParams(NamedTuple):
    """The fields of ``sim.state.Params`` the social-force kernel reads; a recording has no
    arena, so ``half`` puts the walls out of reach."""

    time_step: float
    sf_relaxation_time: float
    sf_agent_strength: float
    sf_agent_range: float
    sf_anisotropy: float
    sf_obstacle_strength: float
    sf_obstacle_range: float
    human_radius: float
    robot_radius: float
    half: float


def simulate(win: Windows, model: str, params: dict[str, float],
             speeds: str = "model", quantiles: int = QUANTILES,
             joint: bool = False) -> np.ndarray:
    """The simulated paths (W, Q, H, 2) of every window's person: at each of ``quantiles``
    speeds of the model's distribution (``speeds="model"``) or at the person's recorded
    speed at ``t0`` (``"observed"``, Q = 1). The others are replayed as recorded, or with
    ``joint`` (own speeds only) those present at ``t0`` are simulated too, each from its
    recorded state towards where its own track ends at its own speed (people who appear
    later are replayed; everybody counts while the recording has them). The simulator's
    step: the preferred velocity heads for the goal at ``min(speed, distance / dt)``, the
    model gives the new velocity, the agent moves by it. ORCA plans with
    ``planning_radius`` for everybody."""
    if model not in MODELS:
        raise FitError(f"crowd model {model!r}: expected one of {', '.join(MODELS)}")
    w, h, n = win.present.shape
    if speeds == "observed":
        quantiles = 1
        speed = np.maximum(np.linalg.norm(win.vel0, axis=1), 0.01)
    elif speeds == "model":
        if joint:
            raise FitError("joint simulation walks everybody at their own speed: "
                           "speeds='observed'")
        speed = np.tile(preferred_speeds(params, quantiles), w)
    else:
        raise FitError(f"speeds {speeds!r}: expected 'model' or 'observed'")
    b = w * quantiles
    a = n + 2  # the person, the others, and an empty last slot (the robot's, unused)
    rep = np.repeat
    pos = np.zeros((b, a, 2))
    vel = np.zeros((b, a, 2))
    pos[:, 0], vel[:, 0] = rep(win.pos0, quantiles, 0), rep(win.vel0, quantiles, 0)
    goal = np.zeros((b, a, 2))
    goal[:, 0] = rep(win.goal, quantiles, 0)
    max_speed = np.full((b, a), 10.0)  # the replayed others' speeds are the recorded ones
    max_speed[:, 0] = speed
    simulated = np.zeros((b, a), np.bool_)
    simulated[:, 0] = True
    if joint:
        simulated[:, 1:n + 1] = win.present[:, 0]
        goal[:, 1:n + 1] = win.others_goal
        max_speed[:, 1:n + 1] = np.maximum(np.linalg.norm(win.others_vel[:, 0], axis=-1), 0.01)
    active = np.zeros((b, a), np.bool_)
    compute = np.zeros((b, a), np.bool_)
    ignore = np.zeros((b, a, a), np.bool_)
    pref = np.zeros((b, a, 2))
    new_vel = np.zeros((b, a, 2))
    out = np.zeros((b, h, 2))
    dt = win.dt
    if model == "orca":
        radius = np.full((b, a), params["planning_radius"])
        verts, vdir = np.zeros((b, 1, 2)), np.zeros((b, 1, 2))
        nxt = prv = np.zeros((b, 1), np.int64)
        convex = np.zeros((b, 1), np.bool_)
        n_verts = np.zeros(b, np.int64)
    else:
        sf = _SFParams(dt, params["relaxation_time"], params["agent_strength"],
                       params["agent_range"], params["anisotropy"], 0.0, 1.0, BODY_RADIUS,
                       BODY_RADIUS, 1e9)
        sfs = _SFState(pos, vel, pref, active, ignore, max_speed, compute,
                       np.ones((b, a), np.bool_), np.zeros(b, np.int64), np.zeros((b, 1, 5)))
    others = slice(1, n + 1)
    for k in range(h):
        replayed = ~simulated[:, others] | (k == 0)
        pos[:, others] = np.where(replayed[..., None], rep(win.others[:, k], quantiles, 0),
                                  pos[:, others])
        vel[:, others] = np.where(replayed[..., None], rep(win.others_vel[:, k], quantiles, 0),
                                  vel[:, others])
        active[:, 0] = True
        active[:, others] = rep(win.present[:, k], quantiles, 0)
        compute[:] = simulated & active
        to_goal = goal - pos
        dist = np.linalg.norm(to_goal, axis=-1)
        step_speed = np.minimum(max_speed, dist / dt)
        pref[:] = np.where((dist > 1e-9)[..., None],
                           to_goal / np.maximum(dist, 1e-9)[..., None] * step_speed[..., None],
                           0.0)
        if model == "orca":
            orca_batch(pos, vel, pref, radius, max_speed, active, compute, ignore, verts, nxt,
                       prv, vdir, convex, n_verts, dt, params["neighbor_dist"], 10,
                       params["time_horizon"], 5.0, new_vel)
        else:
            social_force_batch(sfs, sf, new_vel)
        moved = compute[..., None]
        vel[:] = np.where(moved, new_vel, vel)
        pos[:] = np.where(moved, pos + new_vel * dt, pos)
        out[:, k] = pos[:, 0]
    return out.reshape(w, quantiles, h, 2)


def constant_velocity(win: Windows) -> np.ndarray:
    """The constant-velocity prediction (W, 1, H, 2): the recorded velocity at t0 kept."""
    k = np.arange(1, win.horizon + 1)[None, :, None]
    return (win.pos0[:, None] + win.vel0[:, None] * k * win.dt)[:, None]


def errors(pred: np.ndarray, win: Windows, horizon: int | None = None) -> dict[str, float]:
    """ADE and FDE (m) of predictions (W, Q, H, 2) over the first ``horizon`` steps: per
    window the mean over its Q speeds, then the mean over windows."""
    h = win.horizon if horizon is None else int(horizon)
    if not 1 <= h <= win.horizon:
        raise FitError(f"horizon {h}: the windows have {win.horizon} steps")
    d = np.linalg.norm(pred[:, :, :h] - win.truth[:, None, :h], axis=-1)
    return {"ade": float(d.mean()), "fde": float(d[:, :, -1].mean()), "windows": len(win)}


def objective(win: Windows, model: str, params: dict[str, float],
              horizons: tuple[int, ...]) -> float:
    """What the fit minimises: the mean of the ADEs at ``horizons`` (steps), every person
    at its own recorded speed."""
    pred = simulate(win, model, params, speeds="observed")
    return float(np.mean([errors(pred, win, h)["ade"] for h in horizons]))


@dataclass
class FitResult:
    model: str
    params: dict[str, float]
    objective: float
    default_objective: float
    evaluations: int
    fitted: list[str]

    def as_dict(self) -> dict[str, Any]:
        return {"model": self.model, "params": self.params, "objective": self.objective,
                "default_objective": self.default_objective,
                "evaluations": self.evaluations, "fitted": self.fitted}


def fit(win: Windows, model: str, horizons: tuple[int, ...], *,
        only: list[str] | None = None, start: dict[str, float] | None = None,
        max_evaluations: int = 300) -> FitResult:
    """Fit ``model`` to the windows: the speed distribution by moments, the interaction
    parameters (all of PARAMS[model], or ``only`` those) by bounded Nelder-Mead on the
    parameters scaled to [0, 1], from ``start`` (default: the simulator's defaults)."""
    from scipy.optimize import minimize

    if not len(win):
        raise FitError("no windows to fit")
    base = {**param_dict(model, **(start or {})), **speed_distribution(win)}
    specs = [p for p in PARAMS[model] if only is None or p.name in only]
    if only is not None and len(specs) != len(set(only)):
        raise FitError(f"{model}: unknown parameter in {only}")
    lo = np.array([p.low for p in specs])
    span = np.array([p.high - p.low for p in specs])
    count = 0

    def unpack(z):
        values = lo + np.clip(z, 0.0, 1.0) * span
        return {**base, **dict(zip([p.name for p in specs], map(float, values), strict=True))}

    def f(z):
        nonlocal count
        count += 1
        return objective(win, model, unpack(z), horizons)

    z0 = np.clip((np.array([base[p.name] for p in specs]) - lo) / span, 0.0, 1.0)
    res = minimize(f, z0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * len(specs),
                   options={"maxfev": max_evaluations, "xatol": 1e-3, "fatol": 1e-4,
                            "initial_simplex": _simplex(z0)})
    best = unpack(res.x)
    return FitResult(model, {k: round(v, 4) for k, v in best.items()}, float(res.fun),
                     objective(win, model, param_dict(model), horizons), count,
                     [p.name for p in specs])


def _simplex(z0: np.ndarray, step: float = 0.15) -> np.ndarray:
    """A start simplex of steps of ``step`` (of each range) into the box."""
    pts = [z0]
    for i in range(len(z0)):
        z = z0.copy()
        z[i] = z[i] + step if z[i] + step <= 1.0 else z[i] - step
        pts.append(z)
    return np.array(pts)


def scenario_overrides(model: str, params: dict[str, float]) -> dict[str, Any]:
    """The scenario fields a fitted parameter set sets (``humans.*``). ORCA's planning
    radius is the body radius (``humans.radius``, kept: collisions and sensing use it)
    plus ``safety_margin``, negative where the fit plans narrower than the body."""
    humans: dict[str, Any] = {"pref_speed_min": round(params["pref_speed_min"], 3),
                              "pref_speed_max": round(params["pref_speed_max"], 3)}
    if model == "orca":
        humans.update(safety_margin=round(params["planning_radius"] - BODY_RADIUS, 3),
                      time_horizon=round(params["time_horizon"], 3),
                      neighbor_dist=round(params["neighbor_dist"], 3),
                      social_force_fraction=0.0)
    else:
        humans["social_force"] = {k: round(params[k], 4) for k in (
            "relaxation_time", "agent_strength", "agent_range", "anisotropy")}
        humans["social_force_fraction"] = 1.0
    return {"humans": humans}


def steps_of(seconds: float, dt: float) -> int:
    """A horizon in seconds as a whole number of steps of ``dt`` (at least 1)."""
    return max(1, int(math.floor(seconds / dt + 1e-9)))
