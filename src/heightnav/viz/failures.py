"""The failed episodes of an evaluation, replayed: one GIF each and one viewer page."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..policies.spec import resolve
from .recording import EpisodeRecorder
from .render import record_episode, save_frames
from .viewer import write_page


def save_failures(results: dict[str, Any], out_dir: str | Path, limit: int = 20) -> list[Path]:
    """Render the failed episodes (collision / timeout) of an evaluation as GIFs, and
    all of them in one viewer page (``failures.html``, :mod:`heightnav.viz.viewer`).
    ``results``: what :func:`heightnav.eval.evaluate.evaluate` returns (with records)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    recorded = []
    for name, summary in results["scenarios"].items():
        failed = [r for r in summary["records"] if r["outcome"] != "success"][:limit]
        stem = Path(name).stem  # a scenario given as a YAML path
        if not failed:
            continue
        r = resolve(results["policy"], name)  # once per scenario: one checkpoint read
        for rec in failed:
            recorder = EpisodeRecorder()
            frames, replay = record_episode(r.env, r.policy, rec["seed"],
                                            title=rec["outcome"], recorder=recorder)
            if replay.get("outcome") != rec["outcome"]:
                print(f"warning: seed {rec['seed']} replayed as {replay.get('outcome')}, "
                      f"evaluated as {rec['outcome']}")
            recorded.append(recorder.episode(r.label, stem, rec["seed"], replay))
            written.append(save_frames(frames, out / f"{stem}_{rec['seed']}_{rec['outcome']}.gif"))
    if recorded:
        written.append(write_page(recorded, out / "failures.html",
                                  f"failures of {results['policy']}"))
    return written
