"""``heightnav scenarios``: the shipped scenarios, a line each."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("scenarios", help="list shipped scenarios")
    s.add_argument("--show", default=None, help="print one scenario's full YAML")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..config import load_scenario, scenario_names
    from ..sim.world import build_world

    if args.show:
        import yaml

        # the YAML alone, so that `heightnav scenarios --show train > my.yaml` is a file
        # that --scenario my.yaml loads
        print(yaml.safe_dump(load_scenario(args.show).to_dict(), sort_keys=False), end="")
        return 0
    for name in scenario_names():
        world = build_world(name)
        cfg = world.cfg
        where = f"map {cfg.map.file}" if cfg.map.file else f"{cfg.world.arena_size:g} m arena"
        replay = cfg.humans.replay
        people = (f"recorded {', '.join([*replay.scenes, *replay.files])} (up to "
                  f"{world.human_capacity})" if replay.enabled else
                  f"{cfg.humans.count_min}-{cfg.humans.count_max}")
        d = cfg.drift
        drift = ""
        if d.enabled:
            parts = [f"{d.moved_fraction:.0%} moved {d.move_distance:g} m" if d.moved_fraction
                     else "", f"{d.removed_fraction:.0%} removed" if d.removed_fraction else "",
                     f"{d.unmapped_count} unmapped" if d.unmapped_count else ""]
            drift = "  map drift: " + ", ".join(p for p in parts if p)
        print(f"{name:18s} humans {people}  "
              f"obstacles {cfg.obstacles.count_min}-{cfg.obstacles.count_max}  {where}  "
              f"detection {cfg.sensors.detection_fov:g} deg{drift}")
    return 0
