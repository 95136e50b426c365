"""``heightnav calibrate``: the simulated crowd fitted to recorded pedestrians (real2sim).

Writes ``OUT/ade_fde.md`` (per held-out scene: constant velocity, the default and the
calibrated parameters of each model, ADE / FDE at two horizons), ``OUT/fit.json`` (every
fit) and, with ``--scenario-out``, a scenario file of the parameters fitted on every scene
with its provenance in its header."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

MAIN_SCENES = ["eth", "hotel", "univ", "zara1", "zara2"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser("calibrate", help="fit the simulated crowd to recorded pedestrians")
    c.add_argument("--scene", action="append", default=None,
                   help=f"a shipped recording (repeat; default: {' '.join(MAIN_SCENES)})")
    c.add_argument("--recording", action="append", default=[], metavar="PATH:FPS",
                   help="a recording in the 'frame ped_id x y' format with its frame rate")
    c.add_argument("--model", action="append", choices=["orca", "social_force"], default=None,
                   help="the human model(s) to fit (default: both)")
    c.add_argument("--dt", type=float, default=None,
                   help="time step (s; default: the train scenario's, 0.25)")
    c.add_argument("--horizons", type=float, nargs=2, default=[4.8, 8.0], metavar="S",
                   help="the two horizons (s) of the fit and the table")
    c.add_argument("--stride", type=float, default=2.0,
                   help="seconds between a person's windows")
    c.add_argument("--max-windows", type=int, default=400,
                   help="windows per recording (drawn with --seed; 0: all)")
    c.add_argument("--seed", type=int, default=0,
                   help="the seed that draws the windows kept by --max-windows")
    c.add_argument("--fit-on", action="append", default=None, metavar="SCENE",
                   help="fit on these recordings only (repeat; they must be among the "
                        "recordings) and test on each of the others, instead of leaving "
                        "one scene out at a time; --scenario-out then uses them too")
    c.add_argument("--no-holdout", action="store_true",
                   help="skip the leave-one-scene-out table (only --scenario-out)")
    c.add_argument("--out", type=Path, default=Path("results/calibration"),
                   help="folder of ade_fde.md and fit.json")
    c.add_argument("--scenario-out", type=Path, default=None,
                   help="write the parameters fitted on every recording as a scenario")
    c.add_argument("--scenario-model", choices=["orca", "social_force"], default="orca",
                   help="the model of --scenario-out")
    c.set_defaults(func=run)


def _recordings(args):
    from ..crowds.io import CrowdError, load_recording, load_scene

    recs = [load_scene(name) for name in (args.scene or ([] if args.recording else
                                                         MAIN_SCENES))]
    for item in args.recording:
        path, sep, fps = item.rpartition(":")
        if not sep:
            raise CrowdError(f"--recording {item!r}: expected PATH:FPS")
        try:
            rate = float(fps)
        except ValueError:
            raise CrowdError(f"--recording {item!r}: fps {fps!r} is not a number") from None
        recs.append(load_recording(path, rate))
    if len({r.name for r in recs}) != len(recs):
        raise CrowdError("two recordings share a name")
    return recs


def run(args: argparse.Namespace) -> int:
    from ..config import load_scenario
    from ..crowds.io import CrowdError
    from ..eval import crowd_fit as cf

    models = args.model or list(cf.MODELS)
    dt = args.dt if args.dt is not None else load_scenario("train").world.time_step
    try:
        if not dt > 0 or min(args.horizons) <= 0 or args.stride <= 0:
            raise cf.FitError("--dt, --horizons and --stride must be > 0")
        recs = _recordings(args)
        horizons = tuple(cf.steps_of(h, dt) for h in args.horizons)
        wins = {r.name: cf.recording_windows(r, dt, max(horizons), cf.steps_of(args.stride, dt),
                                             max_windows=args.max_windows or None,
                                             seed=args.seed) for r in recs}
    except (CrowdError, cf.FitError) as err:
        print(f"heightnav calibrate: {err}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    record = {"command": "heightnav calibrate " + shlex.join(sys.argv[2:]), "dt": dt,
              "horizons_steps": horizons, "windows": {k: len(v) for k, v in wins.items()},
              "folds": {}}
    fit_on = list(dict.fromkeys(args.fit_on or []))
    if set(fit_on) - set(wins) or (fit_on and set(fit_on) == set(wins)):
        print(f"heightnav calibrate: --fit-on {' '.join(fit_on)}: must be some, not all, of "
              f"the recordings ({', '.join(wins)})", file=sys.stderr)
        return 2
    record["fit_on"] = fit_on or "the other scenes"
    if not args.no_holdout:
        if len(wins) < 2:
            print("heightnav calibrate: leave-one-scene-out needs >= 2 recordings "
                  "(or --no-holdout)", file=sys.stderr)
            return 2
        fixed = cf.Windows.concat([wins[k] for k in fit_on]) if fit_on else None
        fits: dict[str, object] = {}
        for held in [k for k in wins if k not in fit_on]:
            train = fixed if fixed is not None else cf.Windows.concat(
                [w for k, w in wins.items() if k != held])
            test = wins[held]
            fold = record["folds"][held] = {"constant_velocity": _scores(
                cf.constant_velocity(test), test, horizons)}
            for model in models:
                if fixed is None or model not in fits:  # one fit per fold, or one in all
                    fits[model] = cf.fit(train, model, horizons)
                result = fits[model]
                default = cf.param_dict(model)
                fold[model] = {"fit": result.as_dict()}
                for name, p in (("default", default), ("calibrated", result.params)):
                    for key, mode, joint in ((name, "model", False),
                                             (f"{name}_own_speed", "observed", False),
                                             (f"{name}_joint", "observed", True)):
                        fold[model][key] = _scores(cf.simulate(test, model, p, mode,
                                                               joint=joint), test, horizons)
                print(f"  held out {held}, {model}: ADE {fold[model]['default']['ade'][-1]:.3f}"
                      f" -> {fold[model]['calibrated']['ade'][-1]:.3f} m at {args.horizons[1]} s",
                      flush=True)
        (args.out / "ade_fde.md").write_text(_table(record, models, args.horizons))
    if args.scenario_out is not None:
        every = cf.Windows.concat([wins[k] for k in fit_on] if fit_on else list(wins.values()))
        result = cf.fit(every, args.scenario_model, horizons)
        record["scenario"] = {"path": str(args.scenario_out), **result.as_dict()}
        _write_scenario(args.scenario_out, args.scenario_model, result, record,
                        fit_on or list(wins))
        print(args.scenario_out)
    (args.out / "fit.json").write_text(json.dumps(record, indent=1))
    print(args.out / ("ade_fde.md" if not args.no_holdout else "fit.json"))
    return 0


def _scores(pred, win, horizons) -> dict[str, list[float]]:
    from ..eval.crowd_fit import errors

    got = [errors(pred, win, h) for h in horizons]
    return {"ade": [round(g["ade"], 4) for g in got], "fde": [round(g["fde"], 4) for g in got]}


def _table(record, models, seconds) -> str:
    h0, h1 = seconds
    loso = record["fit_on"] == "the other scenes"
    source = record["fit_on"] if loso else ", ".join(record["fit_on"])
    title = "leave one scene out" if loso else f"fitted on {source}, tested on the others"
    lines = [f"# Real2sim: simulated against recorded pedestrians, {title}", "",
             f"Written by `{record['command']}`. Each row: a recorded person walked by the "
             "model for the horizon from its recorded state towards where its track ends, "
             f"among the others replayed; the model fitted on {source}. Cell: ADE / "
             f"FDE (m) at {h0} s and at {h1} s. *Model speeds*: the mean error over the "
             "speed distribution's quantiles (how the simulator draws people); *own speed*: "
             "each person at its recorded speed at the start (what the fit minimises); "
             "*all simulated*: the others present at the start simulated too, each towards "
             "its own track's end at its own speed.", "",
             f"Windows per scene: {', '.join(f'{k} {v}' for k, v in record['windows'].items())}"
             f"; time step {record['dt']} s.", "",
             "| held-out scene | predictor | ADE / FDE " + f"{h0} s | ADE / FDE {h1} s |",
             "|---|---|---|---|"]
    for held, fold in record["folds"].items():
        rows = [("constant velocity", fold["constant_velocity"])]
        for m in models:
            for key, text in (("default", "default"), ("calibrated", "calibrated"),
                              ("default_own_speed", "default, own speed"),
                              ("calibrated_own_speed", "calibrated, own speed"),
                              ("default_joint", "default, all simulated"),
                              ("calibrated_joint", "calibrated, all simulated")):
                rows.append((f"{m} {text}", fold[m][key]))
        for name, s in rows:
            lines.append(f"| {held} | {name} | {s['ade'][0]:.3f} / {s['fde'][0]:.3f} | "
                         f"{s['ade'][1]:.3f} / {s['fde'][1]:.3f} |")
    lines += ["", "Fitted parameters per fold:", ""]
    for held, fold in record["folds"].items():
        for m in models:
            p = fold[m]["fit"]["params"]
            lines.append(f"- for {held}, {m}: " + ", ".join(f"{k} {v:g}"
                                                            for k, v in p.items()))
    return "\n".join(lines) + "\n"


def _write_scenario(path: Path, model: str, result, record, scenes: list[str]) -> None:
    import yaml

    from ..config import load_scenario
    from ..eval.crowd_fit import scenario_overrides

    over = scenario_overrides(model, result.params)
    load_scenario("train", over)  # valid, or the config's own error
    name = path.stem
    head = ["# The train world with its simulated people calibrated on recorded pedestrians",
            f"# (issue 45, real2sim): {model} fitted to {', '.join(scenes)}",
            f"# ({sum(record['windows'][k] for k in scenes)} windows of "
            f"{record['horizons_steps'][-1]} "
            f"steps of {record['dt']} s).",
            f"# Fit: {record['command']}",
            f"# Objective (mean ADE at the horizons, own speeds): default "
            f"{result.default_objective:.3f} m -> fitted {result.objective:.3f} m.",
            f"# Fitted: {', '.join(f'{k} {v:g}' for k, v in result.params.items())}."]
    body = yaml.safe_dump({"name": name, **over}, sort_keys=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(head) + "\n" + body)
