"""``heightnav report``: results JSONs -> the paper's Table II layout (methods x scenarios)
as Markdown, CSV and LaTeX, the best value per scenario and column in bold."""

from __future__ import annotations

import csv
import io
import json
import math
import sys
from pathlib import Path
from typing import Any

from .evaluate import TABLE_SCENARIOS
from .plots import save_figure

# column -> (label, higher is better?)
COLUMNS = {
    "success_rate": ("Success", True),
    "collision_rate": ("Coll.", False),
    "human_collision_rate": ("Coll. human", False),
    "obstacle_collision_rate": ("Coll. obst.", False),
    "wall_collision_rate": ("Coll. wall", False),
    "timeout_rate": ("Timeout", False),
    "nav_time": ("Nav. time (s)", False),
    "path_length": ("Path (m)", False),
    "reverse_fraction": ("Reverse", False),
}


def load_results(paths: list[str | Path]) -> list[dict[str, Any]]:
    out = []
    for p in paths:
        try:
            data = json.loads(Path(p).read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise ValueError(f"{p}: not a heightnav eval JSON ({err})") from None
        if not isinstance(data, dict) or not isinstance(data.get("scenarios"), dict):
            raise ValueError(f"{p}: not a heightnav eval JSON (no 'scenarios' mapping)")
        for scen, metrics in data["scenarios"].items():
            if not isinstance(metrics, dict):
                raise ValueError(f"{p}: scenario {scen!r} holds {type(metrics).__name__}, "
                                 "not a metrics mapping")
        if not isinstance(data.get("name", ""), str):
            raise ValueError(f"{p}: 'name' must be a string")
        data.setdefault("name", Path(p).stem)
        if data.get("partial"):
            # an eval that stopped early: its rows say so, never pass as complete
            data["name"] = f"{data['name']} (partial)"
            print(f"warning: {p} is a partial eval (stopped after "
                  f"{len(data['scenarios'])} scenario(s))", file=sys.stderr)
        out.append(data)
    return out


# heightnav's DWA and ORCA are tuned planners, much stronger than the paper's baselines:
# every table says which is which
METHOD_LABELS = {"dwa": "DWA (tuned)", "orca": "ORCA (tuned)",
                 "dwa_reference": "DWA (paper's)", "orca_reference": "ORCA (paper's)"}


def method_label(name: str) -> str:
    return METHOD_LABELS.get(name, name)


def table_rows(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (scenario, method) with the table's columns and bold flags."""
    scenarios = [s for s in TABLE_SCENARIOS if any(s in r["scenarios"] for r in results)]
    scenarios += sorted({s for r in results for s in r["scenarios"]} - set(scenarios))
    rows = []
    for scen in scenarios:
        group = [(r["name"], r["scenarios"][scen]) for r in results if scen in r["scenarios"]]
        best = {}
        for col, (_, higher) in COLUMNS.items():
            vals = [m[col] for _, m in group if _finite(m.get(col))]
            if vals:
                best[col] = max(vals) if higher else min(vals)
        for name, m in group:
            row = {"scenario": scen, "method": method_label(name), "episodes": m.get("episodes")}
            for col in COLUMNS:
                v = m.get(col)
                row[col] = v
                row[col + "_best"] = _finite(v) and col in best and v == best[col]
            rows.append(row)
    return rows


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def _fmt(v: Any, col: str) -> str:
    if not _finite(v):
        return "-"
    return f"{v:.2f}" if col in ("nav_time", "path_length") else f"{v:.2f}"


def to_markdown(rows: list[dict[str, Any]]) -> str:
    head = "| Scenario | Method | " + " | ".join(lbl for lbl, _ in COLUMNS.values()) + " |"
    sep = "|" + "---|" * (2 + len(COLUMNS))
    lines = [head, sep]
    for r in rows:
        cells = []
        for col in COLUMNS:
            text = _fmt(r[col], col)
            cells.append(f"**{text}**" if r[col + "_best"] else text)
        lines.append(f"| {r['scenario']} | {r['method']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def to_csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["scenario", "method", "episodes", *COLUMNS])
    for r in rows:
        w.writerow([r["scenario"], r["method"], r["episodes"], *[r[c] for c in COLUMNS]])
    return buf.getvalue()


def to_latex(rows: list[dict[str, Any]]) -> str:
    lines = [r"\begin{tabular}{ll" + "r" * len(COLUMNS) + "}", r"\toprule",
             "Scenario & Method & " + " & ".join(lbl for lbl, _ in COLUMNS.values())
             + r" \\", r"\midrule"]
    last = None
    for r in rows:
        if last is not None and r["scenario"] != last:
            lines.append(r"\midrule")
        last = r["scenario"]
        cells = []
        for col in COLUMNS:
            text = _fmt(r[col], col)
            cells.append(rf"\textbf{{{text}}}" if r[col + "_best"] else text)
        scen = r["scenario"].replace("_", r"\_")
        lines.append(f"{scen} & {r['method'].replace('_', chr(92) + '_')} & "
                     + " & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def plot_bars(rows: list[dict[str, Any]], out: str | Path) -> Path:
    """Success / collision / timeout bars per scenario and method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8), sharey=True)
    width = 0.8 / max(1, len(methods))
    for ax, col in zip(axes, ("success_rate", "collision_rate", "timeout_rate"), strict=True):
        for i, m in enumerate(methods):
            vals = [next((r[col] for r in rows if r["scenario"] == s and r["method"] == m),
                         float("nan")) for s in scenarios]
            ax.bar([k + i * width for k in range(len(scenarios))], vals, width, label=m)
        ax.set_xticks([k + 0.4 - width / 2 for k in range(len(scenarios))])
        ax.set_xticklabels([s.replace("_", "\n") for s in scenarios], fontsize=8)
        ax.set_title(COLUMNS[col][0])
        ax.set_ylim(0, 1)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    return save_figure(fig, out)


def report(paths: list[str | Path], out_dir: str | Path | None = None) -> str:
    rows = table_rows(load_results(paths))
    md = to_markdown(rows)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "table.md").write_text(md)
        (out / "table.csv").write_text(to_csv(rows))
        (out / "table.tex").write_text(to_latex(rows))
        plot_bars(rows, out / "rates.png")
    return md
