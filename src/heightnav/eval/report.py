"""``heightnav report``: results JSONs -> the paper's Table II layout (methods x scenarios)
as Markdown, CSV and LaTeX, the best value per scenario and column in bold."""

from __future__ import annotations

import csv
import gzip
import io
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from . import stats
from .evaluate import TABLE_SCENARIOS
from .plots import save_figure
from .stats import method_of

# column -> (label, higher is better?)
COLUMNS = {
    "success_rate": ("Success", True),
    "collision_rate": ("Coll.", False),
    "human_collision_rate": ("Coll. human", False),
    "at_fault_collision_rate": ("robot at fault", False),
    "hit_collision_rate": ("hit by a person", False),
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
            raw = Path(p).read_bytes()
            if raw[:2] == b"\x1f\x8b":  # gzip: large result sets are stored compressed
                raw = gzip.decompress(raw)
            data = json.loads(raw.decode())
        except (OSError, EOFError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise ValueError(f"{p}: not a heightnav eval JSON ({err})") from None
        if not isinstance(data, dict) or not isinstance(data.get("scenarios"), dict):
            raise ValueError(f"{p}: not a heightnav eval JSON (no 'scenarios' mapping)")
        for scen, metrics in data["scenarios"].items():
            if not isinstance(metrics, dict):
                raise ValueError(f"{p}: scenario {scen!r} holds {type(metrics).__name__}, "
                                 "not a metrics mapping")
        if not isinstance(data.get("name", ""), str):
            raise ValueError(f"{p}: 'name' must be a string")
        data.setdefault("name", Path(p).name.removesuffix(".gz").removesuffix(".json"))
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


def _scenario_order(results: list[dict[str, Any]]) -> list[str]:
    """The results' scenarios: Table II's in the paper's order, then the rest sorted."""
    scenarios = [s for s in TABLE_SCENARIOS if any(s in r["scenarios"] for r in results)]
    return scenarios + sorted({s for r in results for s in r["scenarios"]} - set(scenarios))


def table_rows(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (scenario, method) with the table's columns and bold flags."""
    scenarios = _scenario_order(results)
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


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value for paired binary outcomes: ``b`` pairs where only
    the first method succeeded, ``c`` where only the second did. Under "no difference"
    b ~ Binomial(b + c, 1/2); p = min(1, 2 P(X <= min(b, c)))."""
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def paired_success(records_a: list[dict], records_b: list[dict]) -> dict[str, Any]:
    """Success of two methods on the same episodes (matched by seed)."""
    a = {r["seed"]: bool(r["success"]) for r in records_a}
    b = {r["seed"]: bool(r["success"]) for r in records_b}
    common = sorted(set(a) & set(b))
    only_a = sum(a[s] and not b[s] for s in common)
    only_b = sum(b[s] and not a[s] for s in common)
    return {"pairs": len(common), "only_first": only_a, "only_second": only_b,
            "difference": (only_a - only_b) / len(common) if common else float("nan"),
            "p_value": mcnemar_exact(only_a, only_b)}


def holm_significant(p_values: list[float], alpha: float = 0.05) -> list[bool]:
    """Holm's step-down test over a family of p-values: which stay significant at
    family-wise error ``alpha`` (the k-th smallest is compared with alpha / (m - k + 1),
    stopping at the first that fails)."""
    order = sorted(range(len(p_values)), key=lambda i: p_values[i])
    keep = [False] * len(p_values)
    for rank, i in enumerate(order):
        if p_values[i] > alpha / (len(p_values) - rank):
            break
        keep[i] = True
    return keep


def paired_table(results: list[dict[str, Any]], against: str, alpha: float = 0.05) -> str:
    """``against`` vs every other method on each scenario's shared episodes: exact
    McNemar test on success, '*' where p < alpha, '†' where the difference also survives
    Holm's correction over all the table's tests (many methods x settings: some p <
    0.05 by chance alone)."""
    ref = next((r for r in results if r["name"] == against), None)
    if ref is None:
        raise ValueError(f"--paired-against {against!r}: no result of that name "
                         f"({', '.join(r['name'] for r in results)})")
    rows = []
    for scen, mine in ref["scenarios"].items():
        for other in results:
            theirs = other["scenarios"].get(scen)
            if other is ref or theirs is None or "records" not in mine \
                    or "records" not in theirs:
                continue
            rows.append((scen, other, paired_success(mine["records"], theirs["records"])))
    family = holm_significant([t["p_value"] for _, _, t in rows], alpha)
    lines = [f"| Scenario | {against} vs | episodes | only {against} | only other | "
             "success diff | p (McNemar) |", "|---|---|---|---|---|---|---|"]
    for (scen, other, t), holm in zip(rows, family, strict=True):
        mark = (" *" if t["p_value"] < alpha else "") + (" †" if holm else "")
        lines.append(f"| {scen} | {method_label(other['name'])} | {t['pairs']} | "
                     f"{t['only_first']} | {t['only_second']} | {t['difference']:+.3f} | "
                     f"{t['p_value']:.3g}{mark} |")
    return "\n".join(lines) + f"\n\n\\* p < {alpha}: the success rates differ on the same " \
        f"episodes; † still so after Holm's correction over the table's {len(rows)} tests " \
        f"(family-wise error {alpha}).\n"


def seed_table(results: list[dict[str, Any]]) -> str:
    """Methods run with several seeds (names ``<method>-seed<k>``, as sweeps name them):
    mean and sample standard deviation of the success rate across the seeds."""
    rows = sorted((scen, method, vals) for method, by_scen in
                  stats.per_seed_rates(results).items()
                  for scen, vals in by_scen.items() if scen != "pooled" and len(vals) > 1)
    if not rows:
        return ""
    lines = ["| Scenario | Method | seeds | success mean | sd |", "|---|---|---|---|---|"]
    for scen, method, vals in rows:
        summary = stats.t_interval(vals)
        lines.append(f"| {scen} | {method} | {len(vals)} | {summary.mean:.3f} | "
                     f"{summary.sd:.3f} |")
    return "\n".join(lines) + "\n"


def _shared_successes(first: list[dict[str, Any]], second: list[dict[str, Any]],
                      scenarios: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Success of each run of ``first`` and of ``second`` (seeds x episodes) on the
    episodes (scenario, seed) that every one of those runs has records of."""
    by_run = [{(scen, int(rec["seed"])): bool(rec["success"])
               for scen in scenarios
               for rec in r["scenarios"].get(scen, {}).get("records", [])}
              for r in first + second]
    shared = sorted(set.intersection(*(set(v) for v in by_run)))
    table = np.array([[run[e] for e in shared] for run in by_run], dtype=bool)
    table = table.reshape(len(by_run), len(shared))
    return table[:len(first)], table[len(first):]


def bootstrap_difference(first: np.ndarray, second: np.ndarray, reps: int = 4000,
                         seed: int = 0) -> tuple[float, float, float]:
    """Mean success of method 1 minus method 2 over their seeds, with a 95% interval
    from a paired two-level bootstrap. ``first`` (seeds_1 x episodes) and ``second``
    (seeds_2 x episodes) are successes on the same episodes. Each replicate draws the
    episodes with replacement (shared: the pairing) and each method's seeds with
    replacement, so the interval holds the training-seed spread as well as the
    episode noise; a method with one seed contributes no seed spread."""
    rng = np.random.default_rng(seed)
    episodes = first.shape[1]
    if second.shape[1] != episodes or episodes == 0:
        raise ValueError("bootstrap_difference: both need successes on the same, "
                         "non-empty episode set")
    counts = rng.multinomial(episodes, np.full(episodes, 1.0 / episodes), size=reps)
    # each seed's success rate on each replicate's episode draw: (seeds, reps)
    rate_1 = first.astype(np.float64) @ counts.T / episodes
    rate_2 = second.astype(np.float64) @ counts.T / episodes
    pick_1 = rng.integers(0, first.shape[0], size=(first.shape[0], reps))
    pick_2 = rng.integers(0, second.shape[0], size=(second.shape[0], reps))
    diff = np.take_along_axis(rate_1, pick_1, 0).mean(0) \
        - np.take_along_axis(rate_2, pick_2, 0).mean(0)
    point = float(first.mean() - second.mean())
    low, high = np.quantile(diff, [0.025, 0.975])
    return point, float(low), float(high)


def method_comparison(results: list[dict[str, Any]], against: str) -> str:
    """Method ``against`` (all its seeds) vs every other method (all of theirs), per
    setting and pooled over the settings: difference of the mean success across seeds on
    the episodes every run shares, with the two-level bootstrap's 95% interval. Runs
    without a ``-seed<k>`` name count as one-seed methods."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault(method_of(r["name"]) or r["name"], []).append(r)
    if against not in groups:
        raise ValueError(f"no method {against!r} among the results "
                         f"({', '.join(groups)})")
    scenarios = _scenario_order(results)
    lines = [f"| Scenario | {against} vs | seeds | episodes | {against} | other | "
             "difference (95% interval) |", "|---|---|---|---|---|---|---|"]
    count = 0
    for scen in [*scenarios, "all settings"]:
        scope = scenarios if scen == "all settings" else [scen]
        for method, runs in groups.items():
            if method == against:
                continue
            mine, theirs = _shared_successes(groups[against], runs, scope)
            if mine.shape[1] == 0:
                continue
            point, low, high = bootstrap_difference(mine, theirs)
            mark = " *" if low > 0 or high < 0 else ""
            lines.append(f"| {scen} | {method_label(method)} | {len(groups[against])} vs "
                         f"{len(runs)} | {mine.shape[1]} | {mine.mean():.3f} | "
                         f"{theirs.mean():.3f} | {point:+.3f} ({low:+.3f} to "
                         f"{high:+.3f}){mark} |")
            count += 1
    return "\n".join(lines) + "\n\n\\* the interval excludes 0. Each interval is 95% " \
        f"on its own (no correction over the table's {count}); a method with one seed " \
        "contributes no training-seed spread to it.\n"


def _cell(summary: stats.SeedSummary) -> str:
    if summary.seeds < 2:
        return f"{summary.mean:.3f} (1 seed)"
    return f"{summary.mean:.3f} ± {summary.sd:.3f} ({summary.low:.3f} to {summary.high:.3f})"


def seed_level_table(results: list[dict[str, Any]], reference: str,
                     families: dict[str, list[str]] | None = None) -> str:
    """Methods compared at the seed level (:mod:`heightnav.eval.stats`): per method the
    mean ± sd over its seeds with the t 95% interval (df = seeds - 1), per setting and
    pooled; then each declared family of claims "``reference`` > method" on the pooled
    rates, by Welch's test, Holm-corrected within the family; then the per-setting
    differences, uncorrected (secondary). ``families``: name -> methods (default: one
    family of every other method)."""
    rates = stats.per_seed_rates(results)
    if reference not in rates:
        raise ValueError(f"--seed-level {reference!r}: no such method among the results "
                         f"({', '.join(rates)})")
    others = [m for m in rates if m != reference]
    families = families or {"all": others}
    for name, members in families.items():
        missing = [m for m in members if m not in rates or m == reference]
        if missing:
            raise ValueError(f"--family {name}: {', '.join(missing)}: not a method among "
                             f"the results other than {reference} ({', '.join(others)})")
    scenarios = [s for s in _scenario_order(results) if any(s in r for r in rates.values())]
    cols = [*scenarios, "pooled"]
    lines = ["Per method: success over training seeds, mean ± sd (t 95% interval, "
             "df = seeds - 1); pooled = every setting's episodes together.", "",
             "| Method | seeds | " + " | ".join(cols) + " |", "|---|---|" + "---|" * len(cols)]
    for method, by_scen in rates.items():
        cells = [_cell(stats.t_interval(by_scen[c])) if c in by_scen else "-" for c in cols]
        lines.append(f"| {method_label(method)} | {len(by_scen.get('pooled', []))} | "
                     + " | ".join(cells) + " |")
    ref = rates[reference]
    for name, members in families.items():
        tests = [stats.welch(ref["pooled"], rates[m]["pooled"]) for m in members]
        adjusted = stats.holm_adjust([t.p_value for t in tests])
        lines += ["", f"Family {name!r} (declared in advance): {reference} > each method, "
                  f"pooled; Welch's t-test on the per-seed rates, Holm-corrected over its "
                  f"{sum(not math.isnan(t.p_value) for t in tests)} tests.", "",
                  f"| Claim | seeds | {reference} minus it (95% interval) | df | p | "
                  "p (Holm) | verdict |", "|---|---|---|---|---|---|---|"]
        for m, t, adj in zip(members, tests, adjusted, strict=True):
            lines.append(f"| {reference} > {method_label(m)} | {t.seeds_a} vs {t.seeds_b} | "
                         + _welch_cells(t) + f" | {_p(adj)} | "
                         f"{stats.verdict(t.difference, adj)} |")
    lines += ["", f"Per setting (secondary, no correction): {reference} minus each method, "
              "Welch.", "", "| Setting | Method | seeds | difference (95% interval) | df | "
              "p |", "|---|---|---|---|---|---|"]
    for scen in scenarios:
        for m in others:
            if scen in rates[m] and scen in ref:
                t = stats.welch(ref[scen], rates[m][scen])
                lines.append(f"| {scen} | {method_label(m)} | {t.seeds_a} vs {t.seeds_b} | "
                             + _welch_cells(t) + " |")
    return "\n".join(lines) + "\n"


def _p(p: float) -> str:
    return "-" if math.isnan(p) else f"{p:.3g}"


def _welch_cells(t: stats.WelchResult) -> str:
    if math.isnan(t.p_value):
        return f"{t.difference:+.3f} (needs >= 2 seeds of each) | - | -"
    return (f"{t.difference:+.3f} ({t.low:+.3f} to {t.high:+.3f}) | {t.df:.1f} | "
            f"{_p(t.p_value)}")


def matrix_table(results: list[dict[str, Any]], col: str = "success_rate") -> str:
    """Methods x scenarios: ``col`` with its 95% interval in each cell, the best of each
    scenario in bold (the generalization table: many worlds, one number each)."""
    scenarios: list[str] = []
    for r in results:
        scenarios += [s for s in r["scenarios"] if s not in scenarios]
    label, higher = COLUMNS[col]
    best = {}
    for scen in scenarios:
        vals = [r["scenarios"][scen][col] for r in results
                if scen in r["scenarios"] and _finite(r["scenarios"][scen].get(col))]
        if vals:
            best[scen] = max(vals) if higher else min(vals)
    lines = [f"| {label} (95% interval) | " + " | ".join(scenarios) + " |",
             "|---|" + "---|" * len(scenarios)]
    for r in results:
        cells = []
        for scen in scenarios:
            m = r["scenarios"].get(scen)
            if m is None or not _finite(m.get(col)):
                cells.append("-")
                continue
            text = f"{m[col]:.3f}"
            if m.get(col + "_ci95"):
                lo, hi = m[col + "_ci95"]
                text += f" ({lo:.2f}-{hi:.2f})"
            cells.append(f"**{text}**" if m[col] == best.get(scen) else text)
        lines.append(f"| {method_label(r['name'])} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def report(paths: list[str | Path], out_dir: str | Path | None = None,
           paired_against: str | None = None, matrix: str | None = None,
           seed_level: str | None = None,
           families: dict[str, list[str]] | None = None) -> str:
    """The long table (every column per scenario and method), or with ``matrix`` (a
    column: success_rate, collision_rate, ...) methods x scenarios of that column;
    ``seed_level`` (a method) adds the seed-level comparisons of :func:`seed_level_table`
    (``families``: the declared claims)."""
    results = load_results(paths)
    names = [r["name"] for r in results]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        # the same run twice would be two rows, and two "seeds" of one seed
        raise ValueError(f"results named {', '.join(twice)} given more than once "
                         "(the same run twice, or two runs that share a name)")
    if matrix is not None and matrix not in COLUMNS:
        raise ValueError(f"--matrix {matrix!r}: not a column ({', '.join(COLUMNS)})")
    rows = table_rows(results)
    if matrix is not None:
        md = matrix_table(results, matrix)
    else:
        md = to_markdown(rows)
        seeds = seed_table(results)
        if seeds:
            md += "\nAcross seeds:\n\n" + seeds
    if seed_level:
        md += "\n## Seed level (methods compared by their training seeds)\n\n" + \
            seed_level_table(results, seed_level, families)
    if paired_against:
        md += "\nPer-checkpoint paired comparison (one run against each other run, on " \
            "the same test episodes):\n\n" + \
            paired_table(results, paired_against)
        method = method_of(paired_against)
        if method is not None and sum(method_of(r["name"]) == method for r in results) > 1:
            md += f"\nAcross seeds ({method}'s seeds vs each method's):\n\n" + \
                method_comparison(results, method)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        if matrix is not None:
            (out / f"{matrix}.md").write_text(md)
        else:
            (out / "table.md").write_text(md)
            (out / "table.csv").write_text(to_csv(rows))
            (out / "table.tex").write_text(to_latex(rows))
            plot_bars(rows, out / "rates.png")
    return md
