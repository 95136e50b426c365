"""``heightnav ros``: the ROS 2 policy node, the simulator bridge, the scan filter."""

from __future__ import annotations

import argparse
import json
import sys

from .. import argtypes


def add_parser(sub: argparse._SubParsersAction) -> None:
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
    ros.add_argument("--point-cloud", default=None, choices=["map", "scan", "fused"],
                     help="run: the policy's point cloud: rays on the map (the paper), the "
                          "live scan topic with the detected people removed, or the two "
                          "fused (default: what the policy was trained with)")
    ros.add_argument("--scenario", default="train", help="bridge: scenario")
    ros.add_argument("--seed", type=argtypes.seed, default=0, help="bridge: episode seed")
    ros.add_argument("--world-out", default=None, help="bridge: write the static map here")
    ros.add_argument("--result", default=None, help="bridge: write the episode record here")
    ros.add_argument("--duration", type=argtypes.number(0.0), default=None,
                     help="stop after this many s")
    ros.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=None,
                     help="passed to rclpy (e.g. -p stale_timeout:=0.3)")
    ros.set_defaults(func=run)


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
            node = ros_node.PolicyNode(args.policy, args.map, rects, arena,
                                       point_cloud=args.point_cloud)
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


def run(args: argparse.Namespace) -> int:
    try:
        import rclpy

        from ..deploy import ros_node
    except ImportError as err:
        print(f"heightnav ros: {err}", file=sys.stderr)
        return 2
    ros_args = ["heightnav", "--ros-args", *args.ros_args] if args.ros_args else None
    if args.mode == "run":
        return _ros_run(args, rclpy, ros_node, ros_args)
    rclpy.init(args=ros_args)
    try:
        if args.mode == "scan-filter":
            from ..deploy.scan_filter import make_node
            from ..maps.io import MapError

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
            from ..deploy.sim_bridge import SimBridge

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
