"""ros2 launch finger_bringup finger_graph.launch.py scenario:=contact_10k [record:=bags/run]

For machines with a full ROS 2 Jazzy install (launch and launch_ros are not available as
wheels). It is built from the same graph description and scenario loader as
``python -m finger_bringup.graph``, so both start the same nodes with the same parameters;
tests/test_launch_sync.py checks it.
"""
import os
import tempfile

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from finger_bringup.graph_spec import GRAPH, RECORDER, node_defaults_file, startup_parameters
from finger_bringup.scenario import load_scenario


def nodes_for(scenario_name: str, record: str = '', params_dir: str | None = None):
    scenario = load_scenario(scenario_name)
    files = scenario.write_params_files(params_dir or tempfile.mkdtemp(prefix='finger_graph_'))
    extra = startup_parameters(bool(record))
    actions = [Node(package=spec.package, executable=spec.executable, name=spec.name,
                    parameters=[files[spec.name]] + ([extra[spec.name]] if spec.name in extra else []),
                    output='screen')
               for spec in GRAPH]
    if record:
        actions.append(Node(package=RECORDER.package, executable=RECORDER.executable,
                            name=RECORDER.name,
                            parameters=[node_defaults_file(RECORDER.name), {'output': os.path.abspath(record)}],
                            output='screen'))
    return actions


def _setup(context):
    return nodes_for(LaunchConfiguration('scenario').perform(context),
                     LaunchConfiguration('record').perform(context))


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='contact_10k',
                              description='scenario name (config/scenarios/<name>.yaml) or path'),
        DeclareLaunchArgument('record', default_value='',
                              description='record a rosbag2 MCAP bag into this directory'),
        OpaqueFunction(function=_setup),
    ])
