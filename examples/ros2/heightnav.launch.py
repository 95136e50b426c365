"""ROS 2 launch file for the heightnav policy node (needs a ROS 2 install with `launch`).

    ros2 launch examples/ros2/heightnav.launch.py policy:=hallway.onnx map:=hallway \
        odom_topic:=/odometry/filtered people_topic:=/dr_spaam_detections

heightnav is a pip package, not a colcon package, so the node is started as a process
(``heightnav ros run``) with its ROS parameters passed through ``--ros-args``; the
parameter names are those the node declares (heightnav.deploy.ros_node.PolicyNode).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration

# launch argument -> default; every one is forwarded as a node parameter of that name
PARAMETERS = {
    "odom_topic": "odom",
    "people_topic": "people",
    "goal_topic": "goal",
    "cmd_vel_topic": "cmd_vel",
    "frame_id": "map",
    "stale_timeout": "0.5",
    "watchdog_rate": "10.0",
    "sync_tolerance": "0.02",
    "map_min_blob_cells": "3",
}


def generate_launch_description() -> LaunchDescription:
    args = [DeclareLaunchArgument("policy", description="checkpoint (.pt) or exported "
                                  "policy (.onnx, .pt2)"),
            DeclareLaunchArgument("map", description="map_server YAML, or a shipped map "
                                  "name (hallway, lounge)")]
    args += [DeclareLaunchArgument(name, default_value=value)
             for name, value in PARAMETERS.items()]
    ros_args = []
    for name in PARAMETERS:
        ros_args += ["-p", [name, ":=", LaunchConfiguration(name)]]
    node = ExecuteProcess(
        cmd=["heightnav", "ros", "run", "--policy", LaunchConfiguration("policy"),
             "--map", LaunchConfiguration("map"), "--ros-args", *ros_args],
        output="screen")
    return LaunchDescription([*args, node])
