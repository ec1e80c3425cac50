"""Launch one rotor: the rotor_dynamics node and, optionally, robot_state_publisher.

`ros2 launch rotor_dynamics rotor_dynamics.launch.py [namespace:=NS] [params_file:=F]
[use_sim_time:=true] [publish_robot_description:=true] [robot_state_publisher:=true]`.

The aircraft-motion topics stay relative (`odom`, `imu`, `accel`, `controls` under the namespace);
remap them on the command line or use `tandem.launch.py` as a pattern for shared inputs.
`robot_state_publisher:=true` also starts robot_state_publisher on the URDF that
`rotor-dynamics-urdf` writes for the same parameter file, fed `blade_states` as its joint states,
so RViz and Foxglove get the blade frames on /tf.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import Command, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'rotor_dynamics'
EXECUTABLE = 'rotor_dynamics_node'
URDF_EXECUTABLE = 'rotor-dynamics-urdf'
DEFAULT_CONFIG = 'uh60.yaml'


def generate_launch_description():
    namespace = LaunchConfiguration('namespace')
    params_file = LaunchConfiguration('params_file')
    use_sim_time = ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)
    description = ParameterValue(LaunchConfiguration('publish_robot_description'),
                                 value_type=bool)
    urdf = ParameterValue(Command([PathJoinSubstitution([FindPackageShare(PACKAGE), '..', '..',
                                                         'lib', PACKAGE, URDF_EXECUTABLE]),
                                   ' --params ', params_file, ' --namespace "', namespace, '"']),
                          value_type=str)
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the node (one per rotor)'),
        DeclareLaunchArgument('params_file', default_value=PathJoinSubstitution(
            [FindPackageShare(PACKAGE), 'config', DEFAULT_CONFIG]),
            description='ROS 2 parameter file of the rotor'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='use /clock (a bag played with --clock, a simulator)'),
        DeclareLaunchArgument('publish_robot_description', default_value='false',
                              description='publish the rotor URDF on robot_description'),
        DeclareLaunchArgument('robot_state_publisher', default_value='false',
                              description='also start robot_state_publisher on blade_states'),
        Node(package=PACKAGE, executable=EXECUTABLE, name='rotor_dynamics', namespace=namespace,
             parameters=[params_file, {'use_sim_time': use_sim_time,
                                       'publish_robot_description': description}],
             output='screen', emulate_tty=True),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             namespace=namespace,
             condition=IfCondition(LaunchConfiguration('robot_state_publisher')),
             parameters=[{'robot_description': urdf, 'use_sim_time': use_sim_time}],
             remappings=[('joint_states', 'blade_states')], output='screen'),
    ])
