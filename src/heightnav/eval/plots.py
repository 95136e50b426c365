"""Plots: learning curves (ours against the reference implementation's)."""

from __future__ import annotations

import csv
from pathlib import Path


def _read_curve(path: str | Path, x_key: str, y_key: str) -> tuple[list[float], list[float]]:
    xs, ys = [], []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            try:
                x, y = float(row[x_key]), float(row[y_key])
            except (KeyError, ValueError):
                continue
            if y == y:  # skip NaN (no finished episode yet)
                xs.append(x)
                ys.append(y)
    return xs, ys


def plot_learning_curve(run_csv: str | Path, out: str | Path,
                        reference_csv: str | Path | None = None,
                        label: str = "heightnav HEIGHT") -> Path:
    """Mean episode reward vs env steps; the reference's shipped curve if given
    (columns ``misc/total_timesteps`` and ``eprewmean``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    x, y = _read_curve(run_csv, "timesteps", "ep_reward_mean")
    ax_r.plot(x, y, label=label, color="tab:blue")
    if reference_csv is not None:
        rx, ry = _read_curve(reference_csv, "misc/total_timesteps", "eprewmean")
        ax_r.plot(rx, ry, label="reference implementation", color="tab:gray")
        ax_r.set_xlim(0, max(max(x, default=1), 3e7) * 1.05)
    ax_r.set_xlabel("environment steps")
    ax_r.set_ylabel("mean episode reward (recent episodes)")
    ax_r.legend(loc="lower right")
    ax_r.grid(alpha=0.3)
    for key, color in (("success_rate", "tab:green"), ("collision_rate", "tab:red"),
                       ("timeout_rate", "tab:orange")):
        sx, sy = _read_curve(run_csv, "timesteps", key)
        ax_s.plot(sx, sy, label=key.replace("_rate", ""), color=color)
    ax_s.set_xlabel("environment steps")
    ax_s.set_ylabel("rate over recent training episodes")
    ax_s.set_ylim(0, 1)
    ax_s.legend()
    ax_s.grid(alpha=0.3)
    config = Path(run_csv).parent / "config.yaml"
    scenario = "train"
    if config.exists():
        import yaml

        scenario = (yaml.safe_load(config.read_text()) or {}).get("scenario", scenario)
    title = f"Training on scenario {scenario!r} (paper reward"
    title += ("; the reference curve uses its own reward variant)" if reference_csv
              else ")")
    fig.suptitle(title, fontsize=9)
    return save_figure(fig, out)


def save_figure(fig, out: str | Path) -> Path:
    """Lay out, write (creating the folder) and close a matplotlib figure."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
