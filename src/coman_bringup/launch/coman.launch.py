"""ros2 launch coman_bringup coman.launch.py [mode:=realtime|lockstep] [ik:=true|false]

For machines with a ROS 2 Jazzy install (launch_ros is not on PyPI; on pip-only machines use `coman up`,
which starts the same processes with the same parameters).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

LIMBS = ("waist", "right_leg", "left_leg", "right_arm", "left_arm")  # coman_description.LIMBS


def generate_launch_description():
    config = os.path.join(get_package_share_directory("coman_bringup"), "config")
    mode = LaunchConfiguration("mode")
    nodes = [
        DeclareLaunchArgument("mode", default_value="realtime", description="realtime or lockstep"),
        DeclareLaunchArgument("ik", default_value="true", description="start the whole-body IK"),
        SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        SetEnvironmentVariable("FASTRTPS_DEFAULT_PROFILES_FILE", os.path.join(config, "fastdds_localhost.xml")),
        Node(package="coman_sim_bridge", executable="sim_bridge_node", name="sim_bridge", output="screen",
             parameters=[os.path.join(config, "sim_bridge.yaml"), {"mode": mode}]),
    ]
    for limb in LIMBS:
        nodes.append(Node(package="coman_impedance", executable="impedance_node", namespace="impedance", name=limb,
                          output="screen",
                          parameters=[os.path.join(config, "impedance.yaml"), {"limb": limb}]))
    nodes.append(Node(package="coman_wbc", executable="wbc_node", name="wbc", output="screen",
                      parameters=[os.path.join(config, "wbc.yaml")], condition=IfCondition(LaunchConfiguration("ik"))))
    return LaunchDescription(nodes)
