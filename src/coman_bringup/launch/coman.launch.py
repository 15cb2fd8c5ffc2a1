"""ros2 launch coman_bringup coman.launch.py [mode:=paced|realtime|lockstep] [ik:=true|false]
                                            [limb_processes:=false|true] [standby:=false|true]

For machines with a ROS 2 Jazzy install (launch_ros is not on PyPI; on pip-only machines use `coman up`,
which starts the same processes with the same parameters). The nodes' environment (localhost discovery, Fast DDS
and its discovery profile, one BLAS/OpenMP thread per process, unbuffered output) comes from
coman_bringup.env.graph_settings, the function `coman up` uses too; the parameters files from the same config/.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

from coman_bringup.env import config_file, graph_settings, ik_transport_env
from coman_description.robot import LIMBS


def generate_launch_description():
    mode = LaunchConfiguration("mode")
    actions = [
        DeclareLaunchArgument("mode", default_value="paced", description="paced|realtime|lockstep"),
        DeclareLaunchArgument("ik", default_value="true", description="start the whole-body IK"),
        DeclareLaunchArgument("standby", default_value="false",
                              description="the IK as an active wbc_node and a hot standby (ik_supervisor)"),
        DeclareLaunchArgument("limb_processes", default_value="false",
                              description="one process per limb instead of the five limbs' nodes in one process"),
    ]
    actions += [SetEnvironmentVariable(name, value) for name, value in graph_settings().items()]
    actions.append(Node(package="coman_sim_bridge", executable="sim_bridge_node", name="sim_bridge", output="screen",
                        parameters=[str(config_file("sim_bridge.yaml")), {"mode": mode}]))
    per_limb = LaunchConfiguration("limb_processes")
    # the five limbs' nodes (/impedance/<limb>) in one process, which names them itself (coman_impedance.host) ...
    actions.append(Node(package="coman_impedance", executable="impedance_limbs", namespace="impedance",
                        output="screen", parameters=[str(config_file("impedance.yaml"))], arguments=list(LIMBS),
                        condition=UnlessCondition(per_limb)))
    # ... or one process each
    for limb in LIMBS:
        actions.append(Node(package="coman_impedance", executable="impedance_node", namespace="impedance", name=limb,
                            output="screen", parameters=[str(config_file("impedance.yaml")), {"limb": limb}],
                            condition=IfCondition(per_limb)))
    ik = LaunchConfiguration("ik")
    standby = LaunchConfiguration("standby")
    actions.append(Node(package="coman_wbc", executable="wbc_node", name="wbc", output="screen",
                        parameters=[str(config_file("wbc.yaml"))], additional_env=ik_transport_env(graph_settings()),
                        condition=IfCondition(PythonExpression(["'", ik, "' == 'true' and '", standby, "' != 'true'"]))))
    # the pair: ik_supervisor starts the IKs (wbc_1, wbc_2, ...) itself, as their parent (docs/faults.md)
    actions.append(Node(package="coman_bringup", executable="ik_supervisor", name="wbc_supervisor", output="screen",
                        parameters=[{"params_file": str(config_file("wbc.yaml"))}],
                        condition=IfCondition(PythonExpression(["'", ik, "' == 'true' and '", standby, "' == 'true'"]))))
    return LaunchDescription(actions)
