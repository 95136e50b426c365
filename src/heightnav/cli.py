"""The ``heightnav`` command: ``heightnav <subcommand> --help`` for each."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import argtypes
from .extras import RUNTIMES

VIDEO_SUFFIXES = (".gif", ".mp4", ".png")
POLICY_SPEC = ("a planner, a shipped model (height, height_hallway, ...; heightnav models "
               "lists them), a model file (.npz), untrained:<network>, or a checkpoint file")
RUNTIME_HELP = ("how a trained network runs: torch, numpy (the NumPy runtime, model files "
                "only) or auto (torch where installed, else numpy)")


def _default_policy() -> str:
    """The shipped HEIGHT, or the goal seeker in a checkout without weights."""
    from .modelfile import shipped_model

    return "height" if shipped_model("height") is not None else "goal_seeker"


def _cmd_demo(args: argparse.Namespace) -> int:
    from .viz.render import record_episode, save_frames

    spec = args.policy or _default_policy()
    policy, env, name = _policy_and_env(spec, args.scenario, None, args.runtime)
    what = ("the trained HEIGHT policy shipped with heightnav" if spec == "height"
            else f"policy {spec}")
    print(f"heightnav demo: scenario {env.cfg.name!r}, seed {args.seed}, {what}")
    frames, record = record_episode(env, policy, args.seed, title=name)
    out = save_frames(frames, args.out)
    print(f"episode: {record.get('outcome', 'unfinished')} after {record.get('steps', '?')} "
          f"steps, path {record.get('path_length', float('nan')):.2f} m -> {out}")
    return 0


def _policy_and_env(spec: str, scenario: str, overrides: list[str] | None,
                    runtime: str = "auto"):
    """A registered policy name or a checkpoint path -> (policy, batch-of-one env, label):
    the label names a shipped model by its name (height_robust), not its network's."""
    from .policies.spec import resolve

    r = resolve(spec, scenario, overrides, runtime=runtime)
    return r.policy, r.env, r.label


def _cmd_render(args: argparse.Namespace) -> int:
    from .viz.render import record_episode, save_frames, side_by_side

    videos, records = [], []
    for spec in (args.policy or _default_policy()).split(","):
        policy, env, name = _policy_and_env(spec, args.scenario, args.set, args.runtime)
        frames, record = record_episode(env, policy, args.seed, args.max_steps, title=name)
        videos.append(frames)
        records.append({"policy": spec, "frames": len(frames), **record})
    frames = videos[0] if len(videos) == 1 else side_by_side(videos)
    out = save_frames(frames, args.out, fps=args.fps)
    for rec in records:
        if "outcome" in rec:
            print(f"{rec['policy']}: {rec['outcome']} after {rec['steps']} steps, path "
                  f"{rec['path_length']:.2f} m")
        else:
            print(f"{rec['policy']}: still running after {rec['frames'] - 1} steps "
                  "(--max-steps)")
    print(f"seed {args.seed}: {len(frames)} frames -> {out}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from .viz import viewer

    episodes = []
    for source in args.sources:
        path = Path(source)
        if path.is_dir():
            ckpt = viewer.run_checkpoint(path)
            own = path / "scenario.yaml"  # the run's resolved training scenario
            scenario = args.scenario or (str(own) if own.exists() else "train")
            print(f"{source}: {ckpt.name} on {Path(scenario).stem}")
            episodes += viewer.record(str(ckpt), scenario, viewer.parse_seeds(args.seeds),
                                      label=f"{path.name}:{ckpt.stem}", progress=True,
                                      runtime=args.runtime)
        elif path.is_file():
            print(f"{source}: replaying its {args.outcome} episodes (at most {args.limit} "
                  "per scenario)")
            episodes += viewer.from_results(path, args.outcome, args.limit, progress=True)
        else:
            print(f"heightnav view: {source}: no such results file or run folder",
                  file=sys.stderr)
            return 2
    if args.policy:
        for spec in args.policy.split(","):
            episodes += viewer.record(spec, args.scenario or "train",
                                      viewer.parse_seeds(args.seeds), args.set, progress=True,
                                      runtime=args.runtime)
    if not args.sources and not args.policy:
        print("heightnav view: give a results JSON, a run folder or --policy",
              file=sys.stderr)
        return 2
    if args.outcome != "all":
        keep = viewer.OUTCOME_FILTERS[args.outcome]
        episodes = [ep for ep in episodes if keep(ep["outcome"])]
    out = viewer.write_page(episodes, args.out, args.title)
    size = out.stat().st_size / 1e6
    print(f"{len(episodes)} episodes -> {out} ({size:.1f} MB); open it in a browser")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from .rl.ppo import train

    if args.resume:
        if args.config or args.policy or args.scenario or args.init:
            print("heightnav train: --resume continues the stored config; amend it with "
                  "--set only", file=sys.stderr)
            return 2
        overrides = [*(args.set or []), *([f"device={args.device}"] if args.device else [])]
        result = train(out=args.resume, overrides=overrides, resume=True,
                       progress=not args.no_progress)
    else:
        overrides = [*(args.set or []), *([f"device={args.device}"] if args.device else [])]
        if args.policy:
            overrides.append(f"policy={args.policy}")
        if args.scenario:
            overrides.append(f"scenario={args.scenario}")
        result = train(args.config, out=args.out, overrides=overrides, init=args.init,
                       progress=not args.no_progress)
    print(json.dumps({k: result[k] for k in ("update", "timesteps", "stopped_by_signal",
                                             "success_rate", "fps") if k in result},
                     default=str))
    if result.get("stopped_by_signal"):
        # interrupted (checkpoint written, --resume continues): not a finished run
        return 128 + int(result["stopped_by_signal"])
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    from .eval.evaluate import (
        EVAL_THREADS,
        evaluate,
        format_summary,
        save_failures,
        select_checkpoint,
        write_results,
    )

    threads = EVAL_THREADS if args.threads is None else args.threads
    policy = args.policy
    if args.checkpoints:
        best, scores = select_checkpoint(args.checkpoints, args.last, args.select,
                                         args.select_episodes, num_envs=args.num_envs,
                                         threads=threads)
        print(f"selected {best} (best {args.select} of the last {len(scores)} checkpoints "
              "on validation seeds)")
        policy = str(best)
    elif policy is None:
        print("heightnav eval: give --policy or --checkpoints", file=sys.stderr)
        return 2
    def partial(results):  # after each scenario: nothing is lost to a later failure
        write_results({**results, "partial": True}, args.json, None)

    results = evaluate(policy, args.scenario, args.episodes, args.seed_offset,
                       num_envs=args.num_envs, progress=not args.no_progress,
                       on_scenario=partial if args.json else None, device=args.device,
                       threads=threads, allow_fallbacks=args.allow_fallbacks,
                       runtime=args.runtime)
    if args.checkpoints:
        results["selection"] = scores
    if args.name:
        results["name"] = args.name
    results["partial"] = bool(results.get("interrupted"))
    write_results(results, args.json, args.csv)
    print(format_summary(results))
    if args.save_failures:
        paths = save_failures(results, args.save_failures, args.max_failures)
        gifs = [p for p in paths if p.suffix == ".gif"]
        print(f"{len(gifs)} failed episodes rendered to {args.save_failures}"
              + (f" (GIFs, and all in {args.save_failures}/failures.html)" if gifs else ""))
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from .eval.report import report

    families = {}
    for item in args.family or []:
        name, sep, members = item.partition("=")
        methods = [m.strip() for m in members.split(",") if m.strip()]
        if not sep or not name.strip() or not methods:
            raise ValueError(f"--family {item!r}: NAME=METHOD,METHOD,...")
        if name.strip() in families:
            raise ValueError(f"--family {name.strip()!r} given twice")
        families[name.strip()] = methods
    if families and not args.seed_level:
        raise ValueError("--family needs --seed-level METHOD (the reference of its claims)")
    print(report(args.results, args.out, args.paired_against, args.matrix,
                 args.seed_level, families or None), end="")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from .rl.checkpoint import write_model_file

    if args.numpy:
        print("heightnav export: --numpy is gone: a model file (--weights NAME.npz) is what "
              "the NumPy runtime reads (heightnav.load, --runtime numpy, the ROS node)",
              file=sys.stderr)
        return 2
    if args.weights:
        print(write_model_file(args.checkpoint, args.weights))
    if args.format:
        from .deploy.graph import SUFFIXES, export_graph

        out = args.out or str(Path(args.checkpoint).with_suffix(SUFFIXES[args.format]))
        print(export_graph(args.checkpoint, out, args.format))
    if not (args.weights or args.numpy or args.format):
        print("heightnav export: give --format and/or --weights", file=sys.stderr)
        return 2
    return 0


def _ros_run(args: argparse.Namespace, rclpy, ros_node, ros_args) -> int:
    """``heightnav ros run``: the policy node. It handles SIGINT / SIGTERM itself (rclpy's
    handlers would shut the context down first) so that it publishes zero velocity
    before it exits, and when --duration ends."""
    import signal

    import numpy as np
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=ros_args, signal_handler_options=SignalHandlerOptions.NO)
    stop: list[int] = []
    old = {s: signal.signal(s, lambda signum, _frame: stop.append(signum))
           for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        rects = arena = None
        if args.world:
            world = json.loads(open(args.world).read())
            rects, arena = np.array(world["rects"]).reshape(-1, 5), world["arena_half"]
        try:
            node = ros_node.PolicyNode(args.policy, args.map, rects, arena)
        except (ValueError, FileNotFoundError, KeyError, RuntimeError) as err:
            # a bad parameter or a policy the node cannot run: refused at start
            msg = err.args[0] if isinstance(err, KeyError) and err.args else err
            print(f"heightnav ros run: {msg}", file=sys.stderr)
            return 2
        ros_node.spin_until(node, lambda: bool(stop), args.duration or 1e12)
        node.halt(f"signal {stop[0]}" if stop else "--duration ended")
        lat = np.array(node.latencies) * 1e3
        if len(lat):
            print(json.dumps({"steps": len(lat), "latency_ms_median": float(np.median(lat)),
                              "latency_ms_p99": float(np.percentile(lat, 99))}), flush=True)
        node.destroy_node()
        return 0
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if rclpy.ok():
            rclpy.shutdown()


def _cmd_ros(args: argparse.Namespace) -> int:
    try:
        import rclpy

        from .deploy import ros_node
    except ImportError as err:
        print(f"heightnav ros: {err}", file=sys.stderr)
        return 2
    ros_args = ["heightnav", "--ros-args", *args.ros_args] if args.ros_args else None
    if args.mode == "run":
        return _ros_run(args, rclpy, ros_node, ros_args)
    rclpy.init(args=ros_args)
    try:
        if args.mode == "scan-filter":
            from .deploy.scan_filter import make_node
            from .maps.io import MapError

            try:
                node = make_node(args.map)
            except (ValueError, MapError, FileNotFoundError) as err:
                print(f"heightnav ros scan-filter: {err}", file=sys.stderr)
                return 2
            from rclpy.executors import ExternalShutdownException

            try:
                ros_node.spin_until(node, lambda: False, args.duration or 1e12)
            except (KeyboardInterrupt, ExternalShutdownException):
                pass
            print(json.dumps({"scans": node.scans, "returns_removed": node.removed}),
                  flush=True)
        else:
            from .deploy.sim_bridge import SimBridge

            node = SimBridge(args.scenario, args.seed, args.result, args.world_out)
            ok = ros_node.spin_until(node, lambda: node.record is not None, args.duration or 600)
            print(json.dumps(node.record if ok else {"outcome": "no result (timeout)"},
                             default=float))
            if not ok:
                return 1
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0


def _cmd_plot_curve(args: argparse.Namespace) -> int:
    from .eval.plots import plot_learning_curve

    if len(args.run) > 1:  # several runs: one figure of all their curves
        from .eval.plots import plot_learning_curves

        if args.reference:
            print("heightnav plot-curve: --reference goes with one run", file=sys.stderr)
            return 2
        try:
            out = plot_learning_curves(args.run, args.out or "learning_curve.png",
                                       mean_over_seeds=args.mean_over_seeds)
        except (FileNotFoundError, ValueError) as err:
            print(f"heightnav plot-curve: {err}", file=sys.stderr)
            return 2
        print(out)
        return 0
    if args.mean_over_seeds:
        print("heightnav plot-curve: --mean-over-seeds goes with several runs", file=sys.stderr)
        return 2
    run = args.run[0]
    run_csv = Path(run if run.endswith(".csv") else f"{run}/progress.csv")
    out = plot_learning_curve(run_csv, args.out or run_csv.parent / "learning_curve.png",
                              args.reference)
    print(out)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    if args.what == "planners":
        from .bench import bench_planners

        bench_planners(args.scenario, args.batch_sizes[0]
                       if args.batch_sizes != [1, 16, 64, 256] else 64,
                       names=args.names.split(",") if args.names else None)
        return 0
    if args.what == "policy":
        from .bench import bench_policy

        bench_policy(args.scenario, args.batch_sizes,
                     names=args.names.split(",") if args.names else None)
        return 0
    if args.what == "train":
        from .bench import bench_train

        bench_train(args.config, args.updates)
        return 0
    from .bench import bench_sim

    sizes = args.batch_sizes
    bench_sim(args.scenario, sizes, args.steps, reference=not args.no_reference,
              reference_steps=args.reference_steps)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import run_sweep, status

    target = Path(args.target)
    if args.ship or args.ship_as:
        from .ship import ShipError
        from .sweep import SweepError, ship_trial

        if not (args.ship and args.ship_as):
            print("heightnav sweep: --ship TRIAL and --as NAME go together", file=sys.stderr)
            return 2
        try:
            dest = ship_trial(target, args.ship, args.ship_as, args.models, args.weights,
                              overwrite=args.force)
        except (ShipError, SweepError) as err:
            print(f"heightnav sweep --ship: {err}", file=sys.stderr)
            return 2
        print(dest)
        return 0
    if args.status:
        print(status(target), end="")
        return 0
    if args.pack:
        from .sweep import SweepError, pack_sweep

        try:
            for line in pack_sweep(target, args.pack):
                print(f"  {line}")
        except SweepError as err:
            print(f"heightnav sweep --pack: {err}", file=sys.stderr)
            return 2
        return 0
    only = [p for p in (args.only or "").split(",") if p.strip()] or None
    if target.is_dir():  # heightnav sweep OUT: continue the sweep stored there
        return run_sweep(None, target, args.max_parallel, args.cpus_per_run, args.backend,
                         args.address, only)
    if args.out is None:
        print("heightnav sweep: give --out DIR for a new sweep", file=sys.stderr)
        return 2
    return run_sweep(target, args.out, args.max_parallel, args.cpus_per_run, args.backend,
                     args.address, only)


def _cmd_models(args: argparse.Namespace) -> int:
    import heightnav.modelfile as modelfile

    from .policies import PLANNER_SUMMARIES

    print("shipped models (--policy NAME, heightnav.load(NAME)); any runs without torch:")
    for name in modelfile.shipped_names():
        meta = modelfile.read_header(modelfile.shipped_model(name))
        cfg, counters = meta["config"], meta.get("counters", {})
        mix = " (a training mix)" if cfg.get("mix") else ""
        steps = counters.get("global_step", 0) / 1e6
        print(f"  {name:<16} {cfg['policy']:<15} trained on {meta['scenario'].get('name', '?')}"
              f"{mix}, {steps:.1f} M env steps, seed {cfg.get('seed', '?')}")
    print("planners (no training):")
    for name, summary in sorted(PLANNER_SUMMARIES.items()):
        print(f"  {name:<16} {summary}")
    print("model cards: models/NAME/README.md in the repository")
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from .config import load_scenario, scenario_names

    if args.show:
        import yaml

        # the YAML alone, so that `heightnav scenarios --show train > my.yaml` is a file
        # that --scenario my.yaml loads
        print(yaml.safe_dump(load_scenario(args.show).to_dict(), sort_keys=False), end="")
        return 0
    for name in scenario_names():
        cfg = load_scenario(name)
        where = f"map {cfg.map.file}" if cfg.map.file else f"{cfg.world.arena_size:g} m arena"
        replay = cfg.humans.replay
        people = (f"recorded {', '.join([*replay.scenes, *replay.files])} (up to "
                  f"{cfg.human_capacity})" if replay.enabled else
                  f"{cfg.humans.count_min}-{cfg.humans.count_max}")
        print(f"{name:18s} humans {people}  "
              f"obstacles {cfg.obstacles.count_min}-{cfg.obstacles.count_max}  {where}  "
              f"detection {cfg.sensors.detection_fov:g} deg")
    return 0


class _HelpWithDefaults(argparse.ArgumentDefaultsHelpFormatter):
    """Every flag's help ends with its default, unless the default is empty (None,
    False) or the help already says what happens by default."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        empty = action.default is None or action.default is False or \
            action.default == argparse.SUPPRESS  # (0 == False: compare by identity)
        if empty or "default" in text:
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpWithDefaults)
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    from ._version import __version__

    p = _Parser(prog="heightnav", description=__doc__)
    p.add_argument("--version", action="version", version=f"heightnav {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    d = sub.add_parser("demo", help="run one episode and write a GIF")
    d.add_argument("--scenario", default="train", help="shipped name or YAML path")
    d.add_argument("--seed", type=argtypes.seed, default=0, help="the episode's seed")
    d.add_argument("--out", type=argtypes.out_file(*VIDEO_SUFFIXES),
                   default="heightnav_demo.gif", help="the episode as .gif, .mp4 or .png")
    d.add_argument("--policy", default=None,
                   help="a planner, a shipped model or a checkpoint (default: height, the "
                        "shipped HEIGHT)")
    d.add_argument("--runtime", default="auto", choices=RUNTIMES, help=RUNTIME_HELP)
    d.set_defaults(func=_cmd_demo)

    r = sub.add_parser("render", help="render one seeded episode (.gif, .mp4, .png strip)")
    r.add_argument("--scenario", default="train", help="shipped name or YAML path")
    r.add_argument("--seed", type=argtypes.seed, default=0, help="the episode's seed")
    r.add_argument("--policy", default=None,
                   help=f"{POLICY_SPEC}; several, comma-separated, side by side (default: "
                        "height, the shipped HEIGHT)")
    r.add_argument("--runtime", default="auto", choices=RUNTIMES, help=RUNTIME_HELP)
    r.add_argument("--out", type=argtypes.out_file(*VIDEO_SUFFIXES), default="episode.gif",
                   help=".gif, .mp4 (heightnav[video]) or .png (a strip of frames)")
    r.add_argument("--fps", type=argtypes.positive, default=10, help="frames per second")
    r.add_argument("--max-steps", type=argtypes.positive, default=None,
                   help="stop after this many steps (default: the scenario's time limit)")
    r.add_argument("--set", nargs="*", default=None, metavar="SECTION.FIELD=VALUE",
                   help="scenario overrides, e.g. humans.count_max=12")
    r.set_defaults(func=_cmd_render)

    v = sub.add_parser("view", help="recorded episodes in one self-contained HTML page "
                       "(scrub steps, rays, attention, side by side)")
    v.add_argument("sources", nargs="*", metavar="RESULTS.json|RUN_DIR",
                   help="an eval results JSON (its episodes replayed by seed) or a "
                        "training run folder (its latest checkpoint)")
    v.add_argument("--policy", default=None,
                   help=f"{POLICY_SPEC}; several, comma-separated")
    v.add_argument("--scenario", default=None, help="with --policy or a run folder "
                   "(default: train, or the run's own scenario)")
    v.add_argument("--seeds", default="0-9", help="with --policy or a run folder: "
                   "e.g. 0-9 or 3,7,12")
    v.add_argument("--outcome", default="all",
                   choices=["all", "success", "failure", "collision", "timeout"],
                   help="keep only these episodes")
    v.add_argument("--limit", type=argtypes.positive, default=50,
                   help="with a results JSON: at most this many episodes per scenario")
    v.add_argument("--set", nargs="*", default=None, metavar="SECTION.FIELD=VALUE",
                   help="scenario overrides (with --policy)")
    v.add_argument("--runtime", default="auto", choices=RUNTIMES, help=RUNTIME_HELP)
    v.add_argument("--title", default="heightnav episodes", help="the page's title")
    v.add_argument("--out", type=argtypes.out_file(".html"), default="episodes.html",
                   help="the page (one self-contained HTML file)")
    v.set_defaults(func=_cmd_view)

    t = sub.add_parser("train", help="train a network with recurrent PPO")
    t.add_argument("--config", default=None,
                   help="training YAML or a shipped config's name (height, reference_ppo)")
    t.add_argument("--policy", default=None, help="registered network (default: the config's)")
    t.add_argument("--scenario", default=None, help="scenario name or YAML (default: config's)")
    t.add_argument("--out", default="runs/height", help="run folder (CSV, TensorBoard, ckpts)")
    t.add_argument("--resume", default=None, metavar="RUN_DIR",
                   help="continue the run in RUN_DIR from its latest checkpoint")
    t.add_argument("--init", default=None, metavar="CHECKPOINT",
                   help="start from these weights (fine-tuning), fresh optimizer and schedule")
    t.add_argument("--set", nargs="*", default=None, metavar="FIELD=VALUE",
                   help="config overrides, e.g. ppo.learning_rate=1e-4 total_steps=1e6")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--device", default=None, choices=["auto", "cpu", "cuda"],
                   help="networks and update on a GPU or the CPU (default: the config's, "
                        "auto)")
    t.set_defaults(func=_cmd_train)

    e = sub.add_parser("eval", help="evaluate a policy or checkpoint on held-out test seeds")
    e.add_argument("--policy", default=None, help=POLICY_SPEC)
    e.add_argument("--checkpoints", default=None, metavar="RUN_DIR",
                   help="pick the best of the run's last checkpoints (validation seeds)")
    e.add_argument("--last", type=argtypes.positive, default=5,
                   help="with --checkpoints: how many")
    e.add_argument("--select", default="success", choices=["success", "return"],
                   help="with --checkpoints: what picks the best one")
    e.add_argument("--select-episodes", type=argtypes.positive, default=200,
                   help="with --checkpoints: validation episodes per checkpoint")
    e.add_argument("--save-failures", default=None, metavar="DIR",
                   help="render failed episodes into DIR: a GIF each and one viewer page "
                        "(failures.html)")
    e.add_argument("--max-failures", type=argtypes.positive, default=20, help="per scenario")
    e.add_argument("--scenario", default="train",
                   help="scenario name or YAML path, several comma-separated, 'all' (Table "
                        "II's five) or 'generalization' (other crowds, recorded people)")
    e.add_argument("--episodes", type=argtypes.positive, default=500,
                   help="test episodes per scenario")
    e.add_argument("--seed-offset", type=argtypes.integer(0), default=0,
                   help="test seeds are TEST_SEED_BASE + offset + k (never used in training)")
    e.add_argument("--num-envs", type=argtypes.positive, default=50,
                   help="episodes run in parallel")
    e.add_argument("--threads", type=argtypes.positive, default=None,
                   help="torch threads (default heightnav.eval.evaluate.EVAL_THREADS = 1: "
                        "with a training beside it, 2 threads ran 40x slower on 2 cores)")
    e.add_argument("--json", type=argtypes.out_file(".json"), default=None,
                   help="write metrics + per-episode records")
    e.add_argument("--name", default=None,
                   help="the results' name in reports (default: the JSON file's name)")
    e.add_argument("--csv", type=argtypes.out_file(".csv"), default=None,
                   help="write per-episode records")
    e.add_argument("--no-progress", action="store_true", help="no progress bars")
    e.add_argument("--allow-fallbacks", action="store_true",
                   help="evaluate a scenario even when over 1%% of its test episodes "
                        "cannot be generated as written (start/goal or crowd placement "
                        "fell back); the summary counts them")
    e.add_argument("--device", default="cpu", choices=["auto", "cpu", "cuda"],
                   help="where a network runs (the simulator is on the CPU)")
    e.add_argument("--runtime", default="auto", choices=RUNTIMES, help=RUNTIME_HELP)
    e.set_defaults(func=_cmd_eval)

    rp = sub.add_parser("report", help="Table II from eval JSONs (Markdown, CSV, LaTeX, PNG)")
    rp.add_argument("results", nargs="+", help="JSON files written by heightnav eval --json")
    rp.add_argument("--out", default=None, help="folder for table.md/.csv/.tex and rates.png")
    rp.add_argument("--paired-against", default=None, metavar="NAME",
                    help="exact McNemar test of NAME's success against every other "
                         "run on the same episodes; if NAME is <method>-seed<k> and more "
                         "seeds of <method> are given, also <method>'s mean over its "
                         "seeds vs each other method's, with a bootstrap interval")
    rp.add_argument("--seed-level", default=None, metavar="METHOD",
                    help="compare METHOD with every other method at the seed level: "
                         "mean, sd and t interval over each method's seeds (runs named "
                         "<method>-seed<k>), Welch's test per claim, Holm-corrected "
                         "within each --family")
    rp.add_argument("--family", action="append", default=None, metavar="NAME=M1,M2,...",
                    help="with --seed-level: a family of claims 'METHOD > Mi' declared "
                         "in advance, pooled over the settings and Holm-corrected "
                         "together (repeatable; default: one family of every method)")
    rp.add_argument("--matrix", default=None, metavar="COLUMN",
                    help="methods x scenarios of one column (success_rate, collision_rate, "
                         "...) with 95%% intervals, written as COLUMN.md under --out")
    rp.set_defaults(func=_cmd_report)

    x = sub.add_parser("export", help="a checkpoint as an ONNX / torch.export graph or a "
                       "model file (.npz, no torch needed to run it)")
    x.add_argument("checkpoint", help="a training checkpoint, a run folder (its latest) or "
                   "a shipped model's name")
    x.add_argument("--format", choices=["onnx", "pt2"], default=None,
                   help="export one recurrent step, GRU state as explicit input/output: "
                        "onnx (onnxruntime, the ROS node) or pt2 (torch.export program; "
                        "TorchScript is gone from PyTorch 2.16)")
    x.add_argument("--out", default=None, help="--format: output file (default: next to "
                   "the checkpoint, .onnx or .pt2)")
    x.add_argument("--weights", type=argtypes.out_file(".npz"), default=None,
                   help="write the network as a model file here (config, scenario, "
                        "weights; what ships and what the NumPy runtime runs)")
    x.add_argument("--numpy", default=None, help=argparse.SUPPRESS)  # gone: --weights
    x.set_defaults(func=_cmd_export)

    ros = sub.add_parser("ros", help="ROS 2: 'run' the policy node, a simulator 'bridge', "
                         "or the 'scan-filter' that removes map returns from a LiDAR scan")
    ros.add_argument("mode", choices=["run", "bridge", "scan-filter"],
                     help="run: the policy node; bridge: the simulator as ROS topics; "
                          "scan-filter: LiDAR returns on the map removed")
    ros.add_argument("--policy", default=None,
                     help="run: checkpoint, or an exported .onnx / .pt2 policy")
    ros.add_argument("--map", default=None, help="run, scan-filter: map_server YAML of the "
                     "environment, or a shipped map's name (hallway, lounge)")
    ros.add_argument("--world", default=None, help="run: world JSON written by the bridge")
    ros.add_argument("--scenario", default="train", help="bridge: scenario")
    ros.add_argument("--seed", type=argtypes.seed, default=0, help="bridge: episode seed")
    ros.add_argument("--world-out", default=None, help="bridge: write the static map here")
    ros.add_argument("--result", default=None, help="bridge: write the episode record here")
    ros.add_argument("--duration", type=argtypes.number(0.0), default=None,
                     help="stop after this many s")
    ros.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=None,
                     help="passed to rclpy (e.g. -p stale_timeout:=0.3)")
    ros.set_defaults(func=_cmd_ros)

    c = sub.add_parser("plot-curve", help="plot a training run's learning curve")
    c.add_argument("run", nargs="+", help="run folder or its progress.csv; several: one "
                   "figure of their success and reward curves (e.g. runs/table2/*)")
    c.add_argument("--reference", default=None, help="reference curve CSV to draw alongside")
    c.add_argument("--mean-over-seeds", action="store_true",
                   help="several runs: one line per network and size, the mean of its "
                   "seeds with a band from the lowest to the highest")
    c.add_argument("--out", type=argtypes.out_file(".png", ".pdf", ".svg"), default=None,
                   help="the figure (default: learning_curve.png beside one run's "
                        "progress.csv; for several runs, in the current folder)")
    c.set_defaults(func=_cmd_plot_curve)

    b = sub.add_parser("bench", help="benchmarks: simulator, networks, planners, trainer")
    b.add_argument("what", choices=["sim", "policy", "planners", "train"],
                   help="sim: env-steps/s; policy: network latency; planners: cost per "
                        "env-step; train: trainer env-steps/s")
    b.add_argument("--config", default=None,
                   help="train: training YAML or shipped name (default: height)")
    b.add_argument("--updates", type=argtypes.positive, default=8,
                   help="train: timed PPO updates")
    b.add_argument("--names", default=None, help="policy: comma-separated networks (all)")
    b.add_argument("--scenario", default="train", help="the world benchmarked")
    b.add_argument("--batch-sizes", type=argtypes.int_list(1), default="1,16,64,256",
                   help="sim: env batch sizes; policy: forward batch sizes (e.g. 1,64,256)")
    b.add_argument("--steps", type=argtypes.positive, default=60000,
                   help="env-steps to time per batch size (at least 20 batch steps)")
    b.add_argument("--no-reference", action="store_true",
                   help="skip the reference-style (pyrvo + PyBullet) stepping")
    b.add_argument("--reference-steps", type=argtypes.positive, default=300,
                   help="sim: env-steps of the reference-style stepping")
    b.set_defaults(func=_cmd_bench)

    sw = sub.add_parser("sweep", help="a grid of training runs: resumable, evaluated, "
                        "reported")
    sw.add_argument("target", help="sweep spec YAML (with --out), or a sweep folder")
    sw.add_argument("--out", default=None, help="folder of the sweep (one run folder per trial)")
    sw.add_argument("--status", action="store_true", help="print the trials' table and exit")
    sw.add_argument("--backend", default="local", choices=["local", "ray"],
                    help="local: subprocesses on this machine; ray: a Ray cluster")
    sw.add_argument("--address", default=None, help="ray: address of a running cluster")
    sw.add_argument("--max-parallel", type=argtypes.positive, default=1,
                    help="trials at once")
    sw.add_argument("--cpus-per-run", type=argtypes.positive, default=None,
                    help="cores pinned to each trial (default: the cores / max-parallel)")
    sw.add_argument("--ship", default=None, metavar="TRIAL",
                    help="write a finished trial as a shipped model (with --as NAME): "
                         "weights-only checkpoint, model card, curves")
    sw.add_argument("--as", dest="ship_as", default=None, metavar="NAME",
                    help="--ship: the model's name (--policy NAME)")
    sw.add_argument("--models", default="models", help="--ship: folder of model folders")
    sw.add_argument("--weights", default=None,
                    help="--ship: where the weights go (default MODELS/NAME/NAME.npz; the "
                         "package's src/heightnav/models/NAME.pt makes --policy NAME work)")
    sw.add_argument("--force", action="store_true",
                    help="--ship: replace an existing model card and weights")
    sw.add_argument("--only", default=None, metavar="PATTERNS",
                    help="comma-separated glob patterns of trial names: run just those, "
                         "in the grid's order (e.g. 'height-seed*,homogat-seed*'); the "
                         "test evaluation runs when they have all finished")
    sw.add_argument("--pack", default=None, metavar="DEST",
                    help="copy the sweep to DEST with only what going on needs (latest "
                         "checkpoints, weights only when finished; curves; test records "
                         "gzipped), to commit or move it; `heightnav sweep DEST` goes on")
    sw.set_defaults(func=_cmd_sweep)

    m = sub.add_parser("models", help="list the shipped models and the planners")
    m.set_defaults(func=_cmd_models)

    s = sub.add_parser("scenarios", help="list shipped scenarios")
    s.add_argument("--show", default=None, help="print one scenario's full YAML")
    s.set_defaults(func=_cmd_scenarios)
    return p


EXTRAS = {"torch": "train", "tensorboard": "train", "scipy": "train", "onnx": "export",
          "onnxscript": "export",
          "onnxruntime": "export", "rclpy": "ros", "ray": "ray", "imageio_ffmpeg": "video",
          "pybullet": "bench"}
"""The extra of pyproject.toml that brings each optional top-level package."""


def _extra_for(module: str | None) -> str:
    top = (module or "").split(".")[0]
    extra = EXTRAS.get(top)
    return f"pip install 'heightnav[{extra}]'" if extra else f"pip install {top}"


def main(argv: list[str] | None = None) -> int:
    from .config import ConfigError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ModuleNotFoundError as err:
        # an optional package (torch: the [train] extra; onnxruntime, rclpy, ...): say
        # which, and the extra that brings it; a module of heightnav's own is a bug
        if (err.name or "").startswith("heightnav"):
            raise
        print(f"heightnav {args.command}: error: this needs the package {err.name!r}, "
              f"which is not installed ({_extra_for(err.name)})", file=sys.stderr)
        return 2
    except (ConfigError, ValueError, RuntimeError, OSError) as err:
        # bad input, files, devices: a message, exit code 2. TypeError, KeyError and the
        # like are bugs: they keep their traceback
        print(f"heightnav {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"heightnav {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
