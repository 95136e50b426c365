"""ROS 2: closed loop through real ROS (bridge + policy node processes), safety rules,
message conversion. Needs the [ros] extra; skipped without it."""

import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import Pose, PoseArray, PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402

from heightnav.core.checkpoint import shipped_checkpoint  # noqa: E402
from heightnav.deploy.controller import ActionIntegrator  # noqa: E402
from heightnav.deploy.harness import cmd_to_action, run_in_process  # noqa: E402
from heightnav.deploy.ros_node import PolicyNode, set_yaw, yaw_of  # noqa: E402
from heightnav.sim.world import build_world  # noqa: E402

CKPT = shipped_checkpoint("height")
needs_ckpt = pytest.mark.skipif(CKPT is None, reason="no shipped HEIGHT checkpoint")


def test_yaw_round_trip_and_command_to_action():
    q = Pose().orientation
    for yaw in np.linspace(-3.1, 3.1, 13):
        set_yaw(q, yaw)
        assert yaw_of(q) == pytest.approx(yaw, abs=1e-12)
    robot = build_world("train").robot
    integ = ActionIntegrator(robot)
    rng = np.random.default_rng(0)
    for a in rng.integers(0, 9, 200):
        v, w = integ.v, integ.w
        nv, nw = integ.apply(int(a))
        b = cmd_to_action(nv, nw, v, w, robot)
        again = ActionIntegrator(robot)
        again.v, again.w = v, w
        assert again.apply(b) == (nv, nw)  # the bridge recovers an equivalent action


@pytest.fixture()
def node():
    os.environ["ROS_DOMAIN_ID"] = "91"
    rclpy.init()
    env_rects = np.array([[3.0, 3.0, 0.5, 0.5, 0.0]])
    n = PolicyNode(str(CKPT), rects=env_rects, arena_half=6.0)
    sent = []
    n._publish = lambda v, w: sent.append((v, w))
    n.sent = sent
    yield n
    n.destroy_node()
    rclpy.shutdown()


def _odom(x, y, yaw, frame="map", t=None):
    t = time.time() if t is None else t  # the node clock is the system clock
    m = Odometry()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = int(t), int((t - int(t)) * 1e9)
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    set_yaw(m.pose.pose.orientation, yaw)
    return m


def _people(points, frame="map", t=None):
    t = time.time() if t is None else t
    m = PoseArray()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = int(t), int((t - int(t)) * 1e9)
    for x, y in points:
        p = Pose()
        p.position.x, p.position.y = x, y
        m.poses.append(p)
    return m


def _goal(x, y, frame="map"):
    m = PoseStamped()
    m.header.frame_id = frame
    m.pose.position.x, m.pose.position.y = x, y
    return m


@needs_ckpt
def test_safety_rules(node):
    # no goal: stand still
    node.on_odom(_odom(0.0, 0.0, 0.0))
    node.on_people(_people([(2.0, 0.0)]))
    assert node.sent[-1] == (0.0, 0.0)
    # a goal: the policy drives (first action changes v or w by one step at most)
    node.on_goal(_goal(-4.0, -4.0))
    node.on_people(_people([(2.0, 0.0)]))
    v, w = node.sent[-1]
    assert abs(v) <= 0.05 + 1e-9 and abs(w) <= 0.1 + 1e-9
    # malformed messages are rejected without a crash
    before = node.odom
    node.on_odom(_odom(float("nan"), 0.0, 0.0))
    node.on_odom(_odom(1.0, 1.0, 0.0, frame="odom"))
    assert node.odom == before
    node.on_goal(_goal(float("nan"), 1.0))
    assert node.goal == (-4.0, -4.0)
    node.on_people(_people([(float("nan"), 1.0), (1.0, 2.0)]))  # NaN detection dropped
    # stale odometry: zero velocity
    node.odom = (0.0, 0.0, 0.0, time.monotonic() - 5.0)
    node.watchdog()
    assert node.sent[-1] == (0.0, 0.0) and node.ctrl.integrator.v == 0.0
    # stale detections likewise
    node.on_odom(_odom(0.0, 0.0, 0.0))
    node.people_stamp = time.monotonic() - 5.0
    node.watchdog()
    assert node.sent[-1] == (0.0, 0.0)
    # goal reached: stop
    node.on_odom(_odom(-3.95, -4.0, 0.0))
    node.on_people(_people([]))
    assert node.reached and node.sent[-1] == (0.0, 0.0)


@needs_ckpt
def test_the_same_detections_twice_are_acted_on_once(node):
    """A repeated message (the simulator bridge re-offers its first state until the node
    answers) must not step the policy twice: one command, one integrator step."""
    node.on_goal(_goal(-4.0, -4.0))
    t = time.time()
    node.on_odom(_odom(0.0, 0.0, 0.0, t=t))
    node.on_people(_people([(2.0, 0.0)], t=t))
    state = (len(node.sent), node.ctrl.integrator.v, node.ctrl.integrator.w)
    node.on_people(_people([(2.0, 0.0)], t=t))
    assert (len(node.sent), node.ctrl.integrator.v, node.ctrl.integrator.w) == state
    node.on_odom(_odom(0.0, 0.0, 0.0, t=t + 0.1))
    node.on_people(_people([(2.0, 0.0)], t=t + 0.1))  # a new instant: acted on
    assert len(node.sent) == state[0] + 1


def _scan(ranges, t=None, increment=2 * math.pi / 180):
    from sensor_msgs.msg import LaserScan

    t = time.time() if t is None else t
    m = LaserScan()
    m.header.frame_id = "base_scan"
    m.header.stamp.sec, m.header.stamp.nanosec = int(t), int((t - int(t)) * 1e9)
    m.angle_min, m.angle_increment, m.range_min, m.range_max = 0.0, increment, 0.0, 25.0
    m.ranges = [float(r) for r in ranges]
    return m


@needs_ckpt
def test_with_the_scan_as_point_cloud_a_missing_stale_or_malformed_scan_stops_the_robot():
    os.environ["ROS_DOMAIN_ID"] = "91"
    rclpy.init()
    try:
        n = PolicyNode(str(CKPT), rects=np.array([[3.0, 3.0, 0.5, 0.5, 0.0]]), arena_half=6.0,
                       point_cloud="scan")
        sent = []
        n._publish = lambda v, w: sent.append((v, w))
        n.on_goal(_goal(-4.0, -4.0))
        n.on_odom(_odom(0.0, 0.0, 0.0))
        n.on_people(_people([(2.0, 0.0)]))  # waits for a scan; the watchdog stops
        n.watchdog()
        assert sent[-1] == (0.0, 0.0) and n.last_stop_reason.startswith("scan stale")
        n.on_scan(_scan([3.0] * 180, increment=0.0))  # malformed: rejected
        n.on_scan(_scan([3.0] * 400))  # more than one turn of beams: rejected
        assert n.scan is None
        n.on_scan(_scan([3.0] * 180))
        n.on_people(_people([(2.0, 0.0)]))
        assert n.last_stop_reason is None and sent[-1] != (0.0, 0.0)
        # the policy saw the scan (3 m everywhere, the person's beam removed), not the map
        obs = n.ctrl.observer.observation((0.0, 0.0, 0.0), 0.0, 0.0, (-4.0, -4.0),
                                          np.zeros((0, 2)), 0.0)
        assert not np.allclose(obs["point_cloud"], 3.0)
        n.scan_arrival = time.monotonic() - 5.0  # stale
        n.watchdog()
        assert sent[-1] == (0.0, 0.0) and n.last_stop_reason.startswith("scan stale")
        n.destroy_node()
    finally:
        rclpy.shutdown()


HALLWAY = shipped_checkpoint("height_hallway")
ATRIUM = shipped_checkpoint("height_atrium")


def _policy_file(kind, tmp_path):
    if kind in ("train", "train_scan"):
        return CKPT, "train"
    if kind == "atrium":
        # the Jackal: commands 3 steps late, acceleration-limited, a 110 degree camera
        return ATRIUM, "atrium"
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnxscript")
    from heightnav.deploy.graph import export_graph

    # the hallway policy steers by the A* sub-goal; the node runs it from ONNX
    return export_graph(HALLWAY, tmp_path / "hallway.onnx"), "hallway"


@pytest.mark.parametrize("kind", [
    pytest.param("train", marks=needs_ckpt),
    pytest.param("train_scan", marks=needs_ckpt),
    pytest.param("hallway", marks=pytest.mark.skipif(HALLWAY is None,
                                                     reason="no shipped hallway checkpoint")),
    pytest.param("atrium", marks=pytest.mark.skipif(ATRIUM is None,
                                                    reason="no shipped atrium checkpoint")),
])
def test_closed_loop_through_ros_matches_the_in_process_run(tmp_path, kind):
    policy, scenario = _policy_file(kind, tmp_path)
    # train_scan: the point cloud is the bridge's LiDAR scan less the detected people
    source = "scan" if kind == "train_scan" else None
    seed = next(s for s in range(20) if run_in_process(str(policy), scenario, s, source)
                ["outcome"] == "success")
    expected = run_in_process(str(policy), scenario, seed, source)
    # 86-90: apart from test_ros_faults.py (58-85) and this file's 91-92, so the files can
    # run side by side (pytest -n 2) without hearing each other
    env = {**os.environ, "ROS_DOMAIN_ID": str(86 + os.getpid() % 5)}
    world, result = tmp_path / "world.json", tmp_path / "result.json"
    cli = [sys.executable, "-m", "heightnav.cli", "ros"]
    bridge = subprocess.Popen([*cli, "bridge", "--scenario", scenario, "--seed", str(seed),
                               "--world-out", str(world),
                               "--result", str(result), "--duration", "120"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 60
    while not world.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    node = subprocess.Popen([*cli, "run", "--policy", str(policy), "--world", str(world),
                             "--duration", "120",
                             *(["--point-cloud", source] if source else []),
                             "--ros-args", "-p", "use_sim_time:=true",
                             # parity, not the safety stops (test_ros_faults has those):
                             # a starved CI core must not trip the 0.5 s default
                             "-p", "stale_timeout:=3.0"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        bridge_out, _ = bridge.communicate(timeout=150)
    finally:
        node.terminate()
        node_out, _ = node.communicate(timeout=30)
    print(bridge_out[-2000:], node_out[-2000:])
    assert bridge.returncode == 0, bridge_out
    assert '"latency_ms_median"' in node_out, node_out  # the node ran and shut down cleanly
    record = json.loads(result.read_text())
    assert record["outcome"] == "success" == expected["outcome"]
    assert record["steps"] == expected["steps"]
    assert math.isclose(record["path_length"], expected["path_length"], rel_tol=1e-9)


@pytest.mark.skipif(HALLWAY is None, reason="no shipped hallway checkpoint")
def test_node_loads_a_map_by_name_and_plans_subgoals_on_it():
    """``--map hallway``: the node's obstacles are the map file's rectangles (map frame)
    and a sub-goal-steered policy gets its A* planner on that map."""
    from heightnav.maps.io import MAP_DIR, load_map, occupancy_to_rects

    os.environ["ROS_DOMAIN_ID"] = "92"
    rclpy.init()
    try:
        n = PolicyNode(str(HALLWAY), map_yaml="hallway")
        s = n.ctrl.observer.state
        expected = occupancy_to_rects(load_map(MAP_DIR / "hallway.yaml"))
        np.testing.assert_array_equal(s.rects[0, :s.n_rects[0]], expected)
        assert n.ctrl.subgoals is not None
        # from the corridor's left end to the room: the sub-goal leads towards the doorway
        sub = n.ctrl.subgoals.subgoal((1.0, 6.3), (10.5, 2.5))
        assert 1.0 < sub[0] < 6.6 and abs(np.hypot(sub[0] - 1.0, sub[1] - 6.3) - 1.5) < 0.3
        n.destroy_node()
    finally:
        rclpy.shutdown()


def test_a_shutdown_between_spins_ends_the_spin_as_a_shutdown():
    """SIGTERM shuts the context down whenever it comes; a spin that starts after that
    must end as a shutdown (the node then reports and exits cleanly), not as rclpy's
    'failed to create timer' error (a CI run of the closed-loop test hit exactly that)."""
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from heightnav.deploy.ros_node import spin_until

    rclpy.init()  # the default context, as the node's process has it
    try:
        node = Node("heightnav_spin_probe")
        assert spin_until(node, lambda: True, 1.0)  # a live context spins
    finally:
        rclpy.shutdown()
    with pytest.raises(ExternalShutdownException):
        spin_until(node, lambda: False, 5.0)
