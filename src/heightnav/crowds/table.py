"""Recordings laid out for the simulator: one read-only table every env reads from.

A replay scenario plays one of several recordings. Each is resampled to the simulator's
time step (times ``playback_rate``), centred on the median of its positions and cut to the
arena: a person counts while inside the arena square (body inside the walls), so a person
who walks out and back in is two pieces. The pieces of one recording are packed into
*slots* (interval colouring, earliest start first): pieces that never overlap in time (with
an empty row between them) share a slot, so a recording needs about as many slots as the
most people ever inside at once. The simulator gives every slot a human index; an env
plays a recording from a start row on.

Rows of all recordings are stacked: recording ``s`` owns rows
``rows[s, 0] .. rows[s, 0] + rows[s, 1] - 1``; row ``rows[s, 0] + k`` is time ``k * dt``
(simulated seconds) of that recording. Velocities are the displacement of the step that
led to the row, over dt (the first row of a piece: that of the next step), as a simulated
human's velocity is the one it moved with.

numpy only (below the config, which asks it for the number of slots).
"""

from __future__ import annotations

import heapq
from functools import lru_cache
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .io import CrowdError, Recording, load_recording, load_scene


class ReplayTable(NamedTuple):
    """Recorded people of a scenario's recordings, on the simulator's time base."""

    xy: np.ndarray  # (N, K, 2) positions in the simulator frame, N rows, K slots
    vel: np.ndarray  # (N, K, 2) velocities (m per simulated second)
    present: np.ndarray  # (N, K) bool: slot k holds a person inside the arena at the row
    rows: np.ndarray  # (R, 2) int64: first row and number of rows of each recording
    flow: np.ndarray  # (R, 2) unit vector of each recording's main walking direction
    centre: np.ndarray  # (R, 2) recording frame -> simulator frame: subtract this
    names: tuple[str, ...]  # the recordings, in table order


def _read_only(table: ReplayTable) -> ReplayTable:
    """Every table is read-only, the empty one too: numba types a read-only array apart
    from a writable one, so a writable empty table would compile every kernel a second
    time (~70 s on a loaded 2-core machine) for the scenarios without recorded people."""
    for array in table[:6]:
        array.setflags(write=False)
    return table


NO_REPLAY = _read_only(ReplayTable(
    np.zeros((0, 0, 2)), np.zeros((0, 0, 2)), np.zeros((0, 0), np.bool_),
    np.zeros((0, 2), np.int64), np.zeros((0, 2)), np.zeros((0, 2)), ()))


def main_direction(recording: Recording) -> np.ndarray:
    """Unit vector of the principal axis of a recording's step velocities (its sign is
    meaningless: people walk both ways)."""
    same = recording.ped_ids[1:] == recording.ped_ids[:-1]
    steps = np.diff(recording.xy, axis=0)[same]
    if len(steps) == 0:
        return np.array([1.0, 0.0])
    _, vectors = np.linalg.eigh(steps.T @ steps)
    axis = vectors[:, -1]
    return axis / np.linalg.norm(axis)


def _pieces(recording: Recording, centre: np.ndarray, dt: float, playback_rate: float,
            inner: float) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(first row, positions, velocities) of every stretch a person spends inside the
    square |x|, |y| <= inner around ``centre``; rows are simulated steps of dt."""
    out = []
    for track in recording.resample(dt * playback_rate):
        pos = track.positions - centre
        if len(pos) > 1:
            step = np.diff(pos, axis=0) / dt
            vel = np.concatenate([step[:1], step])
        else:
            vel = np.zeros_like(pos)
        inside = (np.abs(pos) <= inner).all(axis=1)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            out.append((track.start + int(a), pos[a:b], vel[a:b]))
    return out


def _colour(pieces: list[tuple[int, np.ndarray, np.ndarray]]) -> list[int]:
    """A slot per piece such that pieces of one slot are at least one row apart (an empty
    row between two people in a slot: trails and viewers never join them); as few slots
    as the most pieces, each extended by that row, alive at one row (greedy by start is
    optimal for intervals)."""
    order = sorted(range(len(pieces)), key=lambda p: (pieces[p][0], p))
    free: list[int] = []  # slots free again, smallest first
    busy: list[tuple[int, int]] = []  # (last row, slot)
    slots = [0] * len(pieces)
    n_slots = 0
    for p in order:
        start = pieces[p][0]
        while busy and busy[0][0] < start - 1:
            heapq.heappush(free, heapq.heappop(busy)[1])
        if free:
            slot = heapq.heappop(free)
        else:
            slot, n_slots = n_slots, n_slots + 1
        slots[p] = slot
        heapq.heappush(busy, (start + len(pieces[p][1]) - 1, slot))
    return slots


def _recording(source: str, fps: float | None) -> Recording:
    return load_scene(source) if fps is None else load_recording(source, fps)


@lru_cache(maxsize=8)
def _build(sources: tuple[tuple[str, float | None], ...], dt: float, playback_rate: float,
           arena_size: float, human_radius: float) -> ReplayTable:
    inner = arena_size / 2 - human_radius
    blocks, rows, flows, centres, names = [], [], [], [], []
    first = 0
    for source, fps in sources:
        rec = _recording(source, fps)
        centre = np.median(rec.xy, axis=0)
        pieces = _pieces(rec, centre, dt, playback_rate, inner)
        slots = _colour(pieces)
        n_rows = max((start + len(pos) for start, pos, _ in pieces), default=0)
        # the recording's whole span counts, people inside or not
        duration = (rec.frames.max() - rec.frames.min()) / rec.fps
        n_rows = max(n_rows, int(np.floor(duration / (dt * playback_rate) + 1e-9)) + 1)
        blocks.append((n_rows, max(slots, default=-1) + 1, pieces, slots))
        rows.append((first, n_rows))
        flows.append(main_direction(rec))
        centres.append(centre)
        names.append(rec.name)
        first += n_rows
    n_slots = max((b[1] for b in blocks), default=0)
    xy = np.zeros((first, n_slots, 2))
    vel = np.zeros((first, n_slots, 2))
    present = np.zeros((first, n_slots), np.bool_)
    for (row0, _), (_, _, pieces, slots) in zip(rows, blocks, strict=True):
        for (start, pos, v), slot in zip(pieces, slots, strict=True):
            r = slice(row0 + start, row0 + start + len(pos))
            xy[r, slot] = pos
            vel[r, slot] = v
            present[r, slot] = True
    return _read_only(ReplayTable(xy, vel, present, np.array(rows, np.int64).reshape(-1, 2),
                                  np.array(flows).reshape(-1, 2),
                                  np.array(centres).reshape(-1, 2), tuple(names)))


def replay_table(scenes: list[str], files: dict[str, float], dt: float, playback_rate: float,
                 arena_size: float, human_radius: float) -> ReplayTable:
    """The table of a replay scenario: shipped ``scenes`` by name, then ``files``
    (path -> fps). Built once per distinct arguments and process, and shared (read-only):
    a file edited while the process runs is not read again."""
    if not dt > 0 or not playback_rate > 0:
        raise CrowdError(f"replay table: dt={dt!r} and playback_rate={playback_rate!r} "
                         "must be > 0")
    sources = tuple((name, None) for name in scenes) + tuple(
        (str(Path(path)), float(fps)) for path, fps in files.items())
    return _build(sources, float(dt), float(playback_rate), float(arena_size),
                  float(human_radius))


def scenario_replay(cfg: Any) -> ReplayTable:
    """The table of a scenario's ``humans.replay`` on the simulator's time base
    (``NO_REPLAY`` without replay); ``cfg``: a ``heightnav.config.ScenarioConfig``."""
    r = cfg.humans.replay
    if not r.enabled:
        return NO_REPLAY
    return replay_table(r.scenes, r.files, cfg.world.time_step, r.playback_rate,
                        cfg.world.arena_size, cfg.humans.radius)
