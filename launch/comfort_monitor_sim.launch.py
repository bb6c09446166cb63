"""The comfort monitor with the interaction model publishing segment predictions:
``ros2 launch trc_monitor comfort_monitor_sim.launch.py``.

The same description as comfort_monitor_sim.launch.xml (which trc_launch reads where ROS launch
is absent); test/test_launch_files.py checks that the two agree.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    params_file = LaunchConfiguration('params_file')
    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file',
            default_value=PathJoinSubstitution(
                [FindPackageShare('trc_monitor'), 'config', 'comfort_monitor.yaml']),
            description='ROS 2 parameter file of comfort_monitor'),
        Node(package='trc_monitor', executable='interaction_sim', name='interaction_sim',
             output='screen'),
        Node(package='trc_monitor', executable='comfort_monitor', name='comfort_monitor',
             output='screen', parameters=[params_file]),
    ])
