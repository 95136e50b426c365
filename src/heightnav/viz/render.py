"""Render episodes of the batched simulator with matplotlib (Agg).

A frame shows the arena, obstacles, humans (filled: detected, hollow: not) with
velocity arrows, the robot with its heading and detection field of view, the
artificial point cloud, the goal, trails and a step/time overlay. Everything is
drawn from the simulator state and the observation (the same rays the policy saw).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

ROBOT_COLOR = "#d62728"
HUMAN_SEEN = "#1f77b4"
HUMAN_UNSEEN = "#9aa9b8"
OBSTACLE_COLOR = "#6b6b6b"
MAP_COLOR = "#1f3b8c"  # the robot's map under drift (dashed outlines)


class FrameRenderer:
    """Draws frames of env ``index`` of a :class:`~heightnav.sim.env.BatchedNavEnv`."""

    def __init__(self, env, index: int = 0, size_px: int = 480) -> None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self.env = env
        self.index = index
        dpi = 100
        self.fig = plt.figure(figsize=(size_px / dpi, size_px / dpi), dpi=dpi)
        self.ax = self.fig.add_axes([0, 0, 1, 1])
        self.trail_robot: list[np.ndarray] = []
        self.trail_humans: list[np.ndarray] = []
        self._cmap = None

    def close(self) -> None:
        import matplotlib.pyplot as plt

        plt.close(self.fig)

    def reset_trails(self) -> None:
        self.trail_robot.clear()
        self.trail_humans.clear()

    def _attention_axes(self):
        """Colour bar of the attention weights (created on first use)."""
        if self._cmap is None:
            import matplotlib as mpl

            self._cmap = mpl.colormaps["plasma"]
            cax = self.fig.add_axes([0.955, 0.08, 0.02, 0.5])
            sm = mpl.cm.ScalarMappable(norm=mpl.colors.Normalize(0, 1), cmap=self._cmap)
            self.fig.colorbar(sm, cax=cax).set_label("attention", fontsize=8)
            cax.tick_params(labelsize=7)
        return self._cmap

    def _draw_attention(self, robot, humans, mask, attention, threshold):
        """RH weights as thick lines robot -> human, HH weights as thin lines between
        humans, for weights > ``threshold`` (the paper's attention figure)."""
        cmap = self._attention_axes()
        pos = robot[None, :] + humans[:, :2]
        rh = attention.get("rh")
        hh = attention.get("hh")
        if hh is not None:
            for i in np.flatnonzero(mask):
                for j in np.flatnonzero(mask):
                    if i != j and hh[i, j] > threshold:
                        self.ax.plot(*zip(pos[i], pos[j], strict=True), color=cmap(hh[i, j]),
                                     lw=0.8 + 2 * hh[i, j], alpha=0.8, zorder=3)
        if rh is not None:
            for j in np.flatnonzero(mask):
                if rh[j] > threshold:
                    self.ax.plot(*zip(robot, pos[j], strict=True), color=cmap(rh[j]),
                                 lw=1.5 + 3 * rh[j], zorder=5)
                    self.ax.text(*pos[j], f"{rh[j]:.2f}", fontsize=7, zorder=8,
                                 ha="center", va="center", color="white")

    def draw(self, point_cloud: np.ndarray | None = None, title: str = "",
             attention: dict[str, np.ndarray] | None = None,
             humans: np.ndarray | None = None, human_mask: np.ndarray | None = None,
             threshold: float = 0.1) -> np.ndarray:
        """One RGB frame. ``attention`` ({"rh": (M,), "hh": (M, M)}) with the observed
        ``humans`` (M, 4) and ``human_mask`` it was computed on adds the overlay."""
        from matplotlib.patches import Circle, Polygon, Wedge

        env, b, ax = self.env, self.index, self.ax
        s, cfg = env.state, env.cfg
        half = cfg.world.arena_size / 2
        H = env.max_humans
        robot = s.pos[b, H].copy()
        theta = float(s.theta[b])
        self.trail_robot.append(robot)
        # NaN where a slot is empty: a trail never joins two people who used one slot
        self.trail_humans.append(np.where(s.active[b, :H, None], s.pos[b, :H], np.nan))

        ax.clear()
        ax.set_xlim(-half - 0.3, half + 0.3)
        ax.set_ylim(-half - 0.3, half + 0.9)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.add_patch(Polygon([[-half, -half], [half, -half], [half, half], [-half, half]],
                             closed=True, fill=False, lw=2, ec="black"))
        for k in range(int(s.n_rects[b])):
            ax.add_patch(Polygon(s.verts[b, 4 * k:4 * k + 4], closed=True, fc=OBSTACLE_COLOR,
                                 ec="none"))
        if cfg.drift.enabled:  # the robot's map where it differs from the world: dashed
            for k in range(int(s.n_map_rects[b])):
                ax.add_patch(Polygon(s.map_verts[b, 4 * k:4 * k + 4], closed=True, fill=False,
                                     ec=MAP_COLOR, lw=1.2, ls="--", zorder=2))
        # detection field of view
        fov = cfg.sensors.detection_fov
        if fov < 360:
            ax.add_patch(Wedge(robot, cfg.sensors.detection_range_max,
                               math.degrees(theta) - fov / 2, math.degrees(theta) + fov / 2,
                               fc="#ffdd88", alpha=0.15, ec="none"))
        # point cloud (the rays the policy sees)
        if point_cloud is not None:
            n = len(point_cloud)
            ang = theta + np.arange(n) * (2 * np.pi / n)
            hit = point_cloud < cfg.sensors.ray_range - 1e-6
            px = robot[0] + point_cloud * np.cos(ang)
            py = robot[1] + point_cloud * np.sin(ang)
            ax.scatter(px[hit], py[hit], s=3, c="#ff7f0e", zorder=3)
        trail = np.array(self.trail_robot)
        ax.plot(trail[:, 0], trail[:, 1], color=ROBOT_COLOR, lw=1, alpha=0.6)
        th = np.array(self.trail_humans)
        hr = cfg.humans.radius
        for i in range(H):
            if not s.active[b, i]:
                continue
            ax.plot(th[-30:, i, 0], th[-30:, i, 1], color=HUMAN_SEEN, lw=0.6, alpha=0.4)
            seen = bool(env.detected[b, i])
            color = HUMAN_SEEN if seen else HUMAN_UNSEEN
            ax.add_patch(Circle(s.pos[b, i], hr, fc=color if seen else "white", ec=color,
                                lw=1.5, zorder=4))
            vel = s.vel[b, i]
            if np.hypot(*vel) > 1e-3:
                ax.arrow(*s.pos[b, i], *(vel * 1.5), width=0.02, color=color, zorder=5)
        if attention and humans is not None and human_mask is not None:
            self._draw_attention(robot, humans, human_mask, attention, threshold)
        rr = cfg.robot.radius
        ax.add_patch(Circle(robot, rr, fc=ROBOT_COLOR, ec="black", zorder=6))
        ax.plot([robot[0], robot[0] + 2 * rr * math.cos(theta)],
                [robot[1], robot[1] + 2 * rr * math.sin(theta)], color="black", lw=2, zorder=7)
        goal = s.goal[b, H]
        ax.plot(goal[0], goal[1], marker="*", ms=16, color="gold", mec="black", zorder=6)
        step = int(s.step[b])
        ax.text(-half, half + 0.15, f"step {step}  t={step * cfg.world.time_step:.1f}s  {title}",
                fontsize=9, va="bottom")
        self.fig.canvas.draw()
        buf = np.asarray(self.fig.canvas.buffer_rgba())
        return buf[..., :3].copy()


def render_frame(env, index: int = 0) -> np.ndarray:
    """One RGB frame of env ``index`` (no trails)."""
    r = FrameRenderer(env, index)
    try:
        return r.draw(env._obs["point_cloud"][index])
    finally:
        r.close()


def record_episode(env, policy: Any, seed: int, max_steps: int | None = None,
                   title: str = "", recorder: Any = None
                   ) -> tuple[list[np.ndarray], dict[str, Any]]:
    """Run one episode of ``seed`` in a batch-of-one env and return (frames, record).

    ``policy`` is a planner ``policy(obs) -> actions`` on batched arrays, or a network
    (greedy actions); an attention network's weights are drawn on each frame (frame k
    shows state k and the weights the policy computed from observation k). The episode
    is stepped by :func:`heightnav.viz.recording.play_episode`, as recordings are; a
    ``recorder`` (:class:`~heightnav.viz.recording.EpisodeRecorder`) records the same run.
    """
    from .recording import play_episode

    renderer = FrameRenderer(env, 0)
    frames: list[np.ndarray] = []

    def draw(view) -> None:
        if recorder is not None:
            recorder(view)
        obs = view.obs
        if view.action is None:  # the state after the last step
            frames.append(renderer.draw(obs["point_cloud"][0], title))
        else:
            frames.append(renderer.draw(obs["point_cloud"][0], title, view.attention,
                                        obs.get("humans", [None])[0],
                                        obs.get("human_mask", [None])[0]))

    try:
        record = play_episode(env, policy, seed, max_steps, on_step=draw,
                              on_reward=recorder.reward if recorder is not None else None)
    finally:
        renderer.close()
    return frames, record


def side_by_side(videos: list[list[np.ndarray]]) -> list[np.ndarray]:
    """Frames of several episodes next to each other; shorter ones hold their last frame."""
    length = max(len(v) for v in videos)
    return [np.concatenate([v[min(k, len(v) - 1)] for v in videos], axis=1)
            for k in range(length)]


def save_frames(frames: list[np.ndarray], out: str | Path, fps: int = 10) -> Path:
    """Write frames as .gif, .mp4 (needs imageio-ffmpeg) or a .png strip."""
    import imageio.v2 as imageio

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    suffix = out.suffix.lower()
    if suffix == ".gif":
        imageio.mimsave(out, frames, duration=1000 / fps, loop=0)
    elif suffix == ".mp4":
        try:
            imageio.mimsave(out, frames, fps=fps)
        except (ImportError, ValueError, RuntimeError) as err:
            raise RuntimeError(
                f"writing {out} needs the ffmpeg plugin: pip install 'heightnav[video]' ({err})"
            ) from None
    elif suffix == ".png":
        picks = np.linspace(0, len(frames) - 1, min(6, len(frames))).round().astype(int)
        imageio.imwrite(out, np.concatenate([frames[i] for i in picks], axis=1))
    else:
        raise ValueError(f"{out}: unknown format (use .gif, .mp4 or .png)")
    return out
