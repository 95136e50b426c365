"""``heightnav view``: recorded episodes in one self-contained HTML page.

The page (``viewer.html``, a template shipped with the package) embeds a recording
(:mod:`heightnav.viz.recording`) and draws everything from it: no server, no network
(its Content-Security-Policy forbids any request), so it works from disk and can be
mailed or attached to a supplement. Episodes come from an eval results JSON (its
episodes replayed by seed), a training run folder (its latest checkpoint), or policies
and seeds named on the command line.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from .recording import EpisodeRecorder, play_episode, to_document

OUTCOME_FILTERS = {
    "all": lambda o: True,
    "success": lambda o: o == "success",
    "failure": lambda o: o != "success",
    "collision": lambda o: o.startswith("collision"),
    "timeout": lambda o: o == "timeout",
}


def page_html(episodes: list[dict[str, Any]], title: str = "heightnav episodes") -> str:
    """The viewer page holding ``episodes`` (recorded, arrays still numpy)."""
    import html

    template = resources.files("heightnav.viz").joinpath("viewer.html").read_text()
    # "</" escaped so no string in the data can close the <script> element
    data = json.dumps(to_document(episodes, title)).replace("</", "<\\/")
    return (template.replace("__TITLE__", html.escape(title))
            .replace("__RECORDING__", data))


def write_page(episodes: list[dict[str, Any]], out: str | Path,
               title: str = "heightnav episodes") -> Path:
    if not episodes:
        raise ValueError("no episodes to show (check the outcome filter and the seeds)")
    out = Path(out)
    if out.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"{out}: the viewer page must be an .html file")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(page_html(episodes, title), encoding="utf-8")
    tmp.replace(out)
    return out


def record(policy_spec: str, scenario: str, seeds: Sequence[int],
           overrides: list[str] | None = None, label: str | None = None,
           expected: dict[int, str] | None = None, progress: bool = False,
           runtime: str = "auto") -> list[dict[str, Any]]:
    """Record ``seeds`` of ``policy_spec`` (registered name or checkpoint) on ``scenario``.

    ``expected`` maps seeds to the outcome an evaluation reported; a replay that ends
    differently is reported (it would mean the episode is not a pure function of its seed,
    or the evaluation ran other settings)."""
    from ..policies.spec import resolve

    r = resolve(policy_spec, scenario, overrides, runtime=runtime)
    policy, env, name = r.policy, r.env, r.name
    label = label or (name if name == policy_spec else f"{name}:{Path(policy_spec).name}")
    scen = Path(scenario).stem if Path(scenario).suffix else scenario
    out = []
    for seed in seeds:
        rec = EpisodeRecorder()
        result = play_episode(env, policy, int(seed), on_step=rec, on_reward=rec.reward)
        ep = rec.episode(label, scen, int(seed), result)
        if expected and int(seed) in expected and expected[int(seed)] != ep["outcome"]:
            print(f"warning: {label} seed {seed} on {scen} replayed as {ep['outcome']}, "
                  f"evaluated as {expected[int(seed)]}")
        out.append(ep)
        if progress:
            print(f"  {label} {scen} seed {seed}: {ep['outcome']} ({ep['num_steps']} steps)")
    return out


def from_results(results: dict[str, Any] | str | Path, outcome: str = "all",
                 limit: int | None = 50, progress: bool = False) -> list[dict[str, Any]]:
    """Replay the episodes of an eval results JSON (``heightnav eval --json``), those
    whose outcome passes ``outcome``, at most ``limit`` per scenario."""
    if not isinstance(results, dict):
        path = Path(results)
        try:
            results = json.loads(path.read_text())
        except json.JSONDecodeError as err:
            raise ValueError(f"{path}: not valid JSON ({err})") from None
    if "scenarios" not in results or "policy" not in results:
        raise ValueError("not a heightnav eval results file (no 'policy' / 'scenarios')")
    keep = _outcome_filter(outcome)
    episodes = []
    for name, summary in results["scenarios"].items():
        recs = [r for r in summary.get("records", []) if keep(r["outcome"])][:limit]
        if recs:
            episodes += record(results["policy"], name, [r["seed"] for r in recs],
                               expected={r["seed"]: r["outcome"] for r in recs},
                               progress=progress)
    return episodes


def run_checkpoint(run_dir: str | Path) -> Path:
    """The checkpoint a run folder is viewed with: its latest full checkpoint."""
    folder = Path(run_dir)
    for candidate in (folder / "checkpoints" / "latest.pt", folder / "latest.pt"):
        if candidate.exists():
            return candidate
    numbered = sorted((folder / "checkpoints").glob("update_*.pt"))
    if numbered:
        return numbered[-1]
    raise FileNotFoundError(f"{run_dir}: a run folder without checkpoints")


def _outcome_filter(outcome: str):
    if outcome not in OUTCOME_FILTERS:
        raise ValueError(f"--outcome {outcome!r}: use one of {', '.join(OUTCOME_FILTERS)}")
    return OUTCOME_FILTERS[outcome]


def parse_seeds(text: str) -> list[int]:
    """'0-9', '3,7,12' or a mix ('0-4,10') -> seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            if sep:
                a, b = int(lo), int(hi)
                if b < a:
                    raise ValueError
                seeds += range(a, b + 1)
            else:
                seeds.append(int(part))
        except ValueError:
            raise ValueError(f"--seeds {text!r}: use e.g. 0-9 or 3,7,12") from None
    if not seeds:
        raise ValueError(f"--seeds {text!r}: no seeds")
    return seeds


def read_page(path: str | Path) -> dict[str, Any]:
    """The recording embedded in a viewer page (decoded, as :func:`load_recording`)."""
    from .recording import load_recording

    text = Path(path).read_text(encoding="utf-8")
    start_tag = '<script id="recording" type="application/json">'
    start = text.find(start_tag)
    end = text.find("</script>", start)
    if start < 0 or end < 0:
        raise ValueError(f"{path}: not a heightnav viewer page")
    return load_recording(json.loads(text[start + len(start_tag):end]))
