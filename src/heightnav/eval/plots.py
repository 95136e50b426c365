"""Plots: learning curves (ours against the reference implementation's; several runs
in one figure)."""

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
    # a training mix (progress_mix.csv): each world's success, dashed
    mix_csv = Path(run_csv).parent / "progress_mix.csv"
    if mix_csv.exists():
        with open(mix_csv, newline="") as f:
            rows = list(csv.DictReader(f))
        for k, name in enumerate(dict.fromkeys(r["scenario"] for r in rows)):
            pts = [(float(r["timesteps"]), float(r["success_rate"])) for r in rows
                   if r["scenario"] == name and r["success_rate"] not in ("", "nan")]
            ax_s.plot([p[0] for p in pts], [p[1] for p in pts], ls="--", lw=1,
                      color=("tab:olive", "tab:purple", "tab:cyan", "tab:brown")[k % 4],
                      label=f"success in {name}")
    ax_s.set_xlabel("environment steps")
    ax_s.set_ylabel("rate over recent training episodes")
    ax_s.set_ylim(-0.03, 1.03)  # a rate of 0 or 1 stays visible off the spines
    ax_s.legend(fontsize=8)
    ax_s.grid(alpha=0.3)
    config = Path(run_csv).parent / "config.yaml"
    scenario, mix = "train", {}
    if config.exists():
        import yaml

        data = yaml.safe_load(config.read_text()) or {}
        scenario, mix = data.get("scenario", scenario), data.get("mix") or {}
    title = f"Training on scenario {scenario!r}"
    if mix:
        # an entry is a share, or a named world {scenario, share, overrides}
        shares = {name: float(e["share"] if isinstance(e, dict) else e)
                  for name, e in mix.items()}
        title += f" ({1 - sum(shares.values()):.0%} of the envs) + " + ", ".join(
            f"{name!r} ({share:.0%})" for name, share in shares.items())
    title += " (paper reward"
    title += ("; the reference curve uses its own reward variant)" if reference_csv
              else ")")
    fig.suptitle(title, fontsize=9)
    return save_figure(fig, out)


def run_label(folder: Path) -> str:
    """A run's name in a figure: its folder's, or for a shipped model's ``models/NAME/run``
    the model's (every shipped run folder is called ``run``)."""
    folder = Path(folder).resolve()
    return folder.parent.name if folder.name == "run" else folder.name


def seed_mean_curve(curves: list[tuple[list[float], list[float]]]
                    ) -> tuple[list[float], list[float], list[float], list[float]]:
    """Several seeds' curves of one method as (steps, mean, lowest, highest) on the steps
    of the curve with the most points, cut where the shortest run ends: each curve is
    linearly interpolated there, never extrapolated past its own last point."""
    import numpy as np

    curves = [(np.asarray(x, float), np.asarray(y, float)) for x, y in curves if len(x)]
    if not curves:
        raise ValueError("seed_mean_curve: no curve with a point")
    if any((np.diff(x) <= 0).any() for x, _ in curves):  # np.interp would be silently wrong
        raise ValueError("seed_mean_curve: a curve's steps do not increase")
    start = max(float(x[0]) for x, _ in curves)
    end = min(float(x[-1]) for x, _ in curves)
    grid = max((x for x, _ in curves), key=len)
    grid = grid[(grid >= start) & (grid <= end)]
    if not len(grid):  # the runs do not overlap in steps
        raise ValueError(f"seed_mean_curve: the curves share no steps ({start:g} > {end:g})")
    values = np.stack([np.interp(grid, x, y) for x, y in curves])
    return (grid.tolist(), values.mean(axis=0).tolist(), values.min(axis=0).tolist(),
            values.max(axis=0).tolist())


def plot_learning_curves(run_dirs: list[str | Path], out: str | Path,
                         labels: list[str] | None = None,
                         mean_over_seeds: bool = False) -> Path:
    """Several runs in one figure (e.g. every method of a sweep): the success rate and
    the mean episode reward of recent training episodes against env steps. One colour
    per network and size (from each run's ``config.yaml``), one line style per seed; a run's
    label is ``labels[i]`` or :func:`run_label`. ``mean_over_seeds``: one line per network
    and size instead, the mean of its seeds (:func:`seed_mean_curve`) with the band from
    the lowest to the highest seed, labelled by its lowest drawn seed's run and the
    count of seeds drawn (a seed with no finished episode yet is left out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import yaml

    if not run_dirs:
        raise ValueError("plot_learning_curves: no runs given")
    if labels is not None and len(labels) != len(run_dirs):
        raise ValueError(f"{len(labels)} labels for {len(run_dirs)} runs")
    runs = []  # (network, seed, label, progress.csv)
    for i, run in enumerate(run_dirs):
        run = Path(run)
        csv_path = run / "progress.csv" if run.is_dir() else run
        folder = csv_path.parent
        if not csv_path.exists():
            raise FileNotFoundError(f"{csv_path}: no such file (a run folder or its "
                                    "progress.csv)")
        config = folder / "config.yaml"
        data = (yaml.safe_load(config.read_text()) or {}) if config.exists() else {}
        # a network is its name and its size keywords (HEIGHT tuned and paper-size differ)
        sizes = sorted((data.get("policy_kwargs") or {}).items())
        network = f"{data.get('policy', folder.name)} {sizes}"
        runs.append((network, int(data.get("seed", 0)),
                     labels[i] if labels else run_label(folder), csv_path))
    fig, (ax_s, ax_r) = plt.subplots(1, 2, figsize=(12, 4.5))
    colors: dict[str, str] = {}
    palette = plt.get_cmap("tab10").colors
    styles = ("-", "--", ":", "-.")
    keys = ((ax_s, "success_rate"), (ax_r, "ep_reward_mean"))
    if mean_over_seeds:
        groups: dict[str, list] = {}
        for run in runs:
            groups.setdefault(run[0], []).append(run)
        for network, members in groups.items():
            members.sort(key=lambda r: r[1])
            color = colors.setdefault(network, palette[len(colors) % len(palette)])
            for ax, key in keys:
                # a seed with no finished episode yet (just started) is neither drawn nor
                # counted in the legend: the line is the mean of the seeds it shows
                drawn = [(r, c) for r in members
                         if len((c := _read_curve(r[3], "timesteps", key))[0])]
                if not drawn:
                    continue  # no finished episode yet: nothing to draw, as for one run
                seeds = len({r[1] for r, _ in drawn})
                label = drawn[0][0][2] + (f" ({seeds} seeds)" if seeds > 1 else "")
                x, mean, low, high = seed_mean_curve([c for _, c in drawn])
                ax.plot(x, mean, color=color, lw=1.2, label=label)
                if len(drawn) > 1:
                    ax.fill_between(x, low, high, color=color, alpha=0.25, lw=0)
        title = "Learning curves (one colour per network and size: the mean of its seeds, "\
                "band from the lowest to the highest seed)"
    else:
        for network, seed, label, csv_path in runs:
            color = colors.setdefault(network, palette[len(colors) % len(palette)])
            style = dict(color=color, ls=styles[seed % len(styles)], lw=1.2, label=label)
            for ax, key in keys:
                ax.plot(*_read_curve(csv_path, "timesteps", key), **style)
        title = "Learning curves (colour: network and size, line style: seed)"
    ax_s.set_ylim(-0.03, 1.03)  # a rate of 0 or 1 stays visible off the spines
    ax_s.set_ylabel("success rate (recent training episodes)")
    ax_r.set_ylabel("mean episode reward (recent training episodes)")
    for ax in (ax_s, ax_r):
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    ax_s.legend(fontsize=7, ncol=2, loc="lower right")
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
