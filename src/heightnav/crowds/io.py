"""Loading recorded crowds (``frame ped_id x y`` rows) and putting them on a time base.

A recording numbers video frames; ``fps`` says how many of those make a second, so a
person's rows ``k`` frames apart are ``k / fps`` seconds apart. Files of the literature
keep every 10th frame, but their videos differ (ETH's frame numbers run at 15 fps, the
others at 25): the time base belongs to the file and is never guessed. This module
depends on numpy and yaml only.
"""

from __future__ import annotations

import gzip
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

DATA_DIR = Path(__file__).resolve().parent / "data"


class CrowdError(ValueError):
    """A recording that cannot be read, with the file and the reason."""


@dataclass(frozen=True)
class Track:
    """One person, resampled: positions (T, 2) at times ``(start + k) * dt``."""

    ped_id: int
    start: int
    positions: np.ndarray


@dataclass(frozen=True)
class Recording:
    """The rows of one recording, sorted by person and frame."""

    name: str
    fps: float
    frames: np.ndarray  # (N,) float64 frame numbers
    ped_ids: np.ndarray  # (N,) int64
    xy: np.ndarray  # (N, 2) float64 metres

    @property
    def times(self) -> np.ndarray:
        """Seconds from the recording's first frame, per row."""
        return (self.frames - self.frames.min()) / self.fps

    @property
    def annotation_step(self) -> float:
        """The most common time between a person's consecutive rows (s)."""
        same = self.ped_ids[1:] == self.ped_ids[:-1]
        gaps = np.diff(self.frames)[same]
        if not len(gaps):
            return 0.0
        values, counts = np.unique(np.round(gaps, 6), return_counts=True)
        return float(values[np.argmax(counts)] / self.fps)

    def speeds(self) -> np.ndarray:
        """Speeds (m/s) between each person's consecutive rows one annotation step apart."""
        same = self.ped_ids[1:] == self.ped_ids[:-1]
        dt = np.diff(self.frames) / self.fps
        step = self.annotation_step
        ok = same & np.isclose(dt, step)
        dist = np.linalg.norm(np.diff(self.xy, axis=0), axis=1)
        return dist[ok] / dt[ok]

    def resample(self, dt: float, max_gap_steps: float = 1.5) -> list[Track]:
        """Each person's positions at the times ``k * dt`` (k counted from the
        recording's first frame) inside their annotated span, linearly interpolated
        between rows. A person missing for more than ``max_gap_steps`` annotation steps
        becomes separate tracks (never walked straight through an occlusion)."""
        if not dt > 0:
            raise CrowdError(f"{self.name}: resample step {dt!r} must be > 0")
        out: list[Track] = []
        times = self.times
        limit = max_gap_steps * self.annotation_step + 1e-9
        bounds = np.flatnonzero(np.diff(self.ped_ids)) + 1
        for rows in np.split(np.arange(len(self.frames)), bounds):
            t, xy = times[rows], self.xy[rows]
            pieces = np.split(np.arange(len(t)), np.flatnonzero(np.diff(t) > limit) + 1)
            for piece in pieces:
                tp, xp = t[piece], xy[piece]
                k0, k1 = math.ceil(tp[0] / dt - 1e-9), math.floor(tp[-1] / dt + 1e-9)
                if k1 < k0:
                    continue
                grid = np.arange(k0, k1 + 1) * dt
                pos = np.stack([np.interp(grid, tp, xp[:, 0]), np.interp(grid, tp, xp[:, 1])],
                               axis=1)
                out.append(Track(int(self.ped_ids[rows[0]]), k0, pos))
        return out


def load_recording(path: str | Path, fps: float, name: str | None = None) -> Recording:
    """Rows ``frame ped_id x y [more columns ignored]`` (whitespace or tabs; ``.gz``
    read as gzip) with frame numbers counted at ``fps`` frames per second."""
    path = Path(path)
    label = name or path.name
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise CrowdError(f"{label}: fps={fps!r} must be a positive number (frames per "
                         "second of the file's frame numbers)")
    if not path.exists():
        raise CrowdError(f"{label}: no such file {str(path)!r}")
    try:
        opener = gzip.open if path.suffix == ".gz" else open
        with opener(path, "rt") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as err:
        raise CrowdError(f"{label}: cannot read {str(path)!r}: {err}") from None
    rows = []
    for n, line in enumerate(text.splitlines(), start=1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if len(parts) < 4:
            raise CrowdError(f"{label} line {n}: expected 'frame ped_id x y', got {line!r}")
        try:
            values = [float(v) for v in parts[:4]]
        except ValueError:
            raise CrowdError(f"{label} line {n}: not numbers: {line!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise CrowdError(f"{label} line {n}: not finite: {line!r}")
        rows.append(values)
    if not rows:
        raise CrowdError(f"{label}: no rows in {str(path)!r}")
    data = np.array(rows)
    order = np.lexsort((data[:, 0], data[:, 1]))  # by person, then frame
    data = data[order]
    dup = (np.diff(data[:, 1]) == 0) & (np.diff(data[:, 0]) == 0)
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        raise CrowdError(f"{label}: person {data[i, 1]:g} appears twice in frame "
                         f"{data[i, 0]:g}")
    return Recording(label, float(fps), data[:, 0], data[:, 1].astype(np.int64),
                     data[:, 2:4].copy())


def shipped_scenes() -> dict[str, dict]:
    """The shipped scenes (``data/scenes.yaml``): file, fps and source of each."""
    return yaml.safe_load((DATA_DIR / "scenes.yaml").read_text())


def load_scene(name: str) -> Recording:
    """A shipped scene by name (``eth``, ``hotel``, ``univ``, ``univ3``, ``zara1``,
    ``zara2``)."""
    scenes = shipped_scenes()
    if name not in scenes:
        raise CrowdError(f"crowd scene {name!r}: not shipped (shipped: "
                         f"{', '.join(scenes)})")
    entry = scenes[name]
    return load_recording(DATA_DIR / entry["file"], entry["fps"], name=name)
