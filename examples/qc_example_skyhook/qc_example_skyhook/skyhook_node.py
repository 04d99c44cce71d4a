"""A controller of your own in the loop: a semi-active skyhook, over the topics only.

It answers every ``state`` with one ``actuator_force`` stamped as that state. The skyhook force
-c_sky z1' pushes against the body's absolute velocity; a damper can only give it while it
opposes the suspension's own motion (z1' (z1' - z2') > 0), so otherwise the actuator gives
nothing and the car's passive damper alone acts (the floor). One parameter, ``c_sky`` [N s/m],
which ``ros2 param set`` changes while it runs and the tuner tunes:

    ros2 run qc_example_skyhook skyhook --ros-args -p c_sky:=1500.0
    ros2 run qc_tuner tuner --ros-args -p controller:=skyhook -p "tune:=['/skyhook:c_sky:0:1e4']"
"""

import math

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

C_SKY_MAX = 1e6  # N s/m


class SkyhookNode(Node):
    def __init__(self):
        super().__init__('skyhook')
        self.declare_parameter('c_sky', 1000.0, ParameterDescriptor(
            description='skyhook damping [N s/m], 0 .. 1e6',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=C_SKY_MAX)]))
        self.c_sky = self.get_parameter('c_sky').value
        self.add_on_set_parameters_callback(self.on_set)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)  # as the loop's
        self.force_pub = self.create_publisher(JointState, 'actuator_force', qos)
        self.create_subscription(JointState, 'state', self.on_state, qos)

    def on_set(self, parameters):
        for parameter in parameters:
            if parameter.name == 'c_sky':
                value = parameter.value
                if not isinstance(value, float) or not 0.0 <= value <= C_SKY_MAX:
                    return SetParametersResult(successful=False, reason=(
                        f'c_sky = {value!r} must be a number of N s/m from 0 to {C_SKY_MAX:g}'))
                self.c_sky = value
        return SetParametersResult(successful=True)

    def on_state(self, state):
        if len(state.velocity) != 3:  # not a state of the loop: no answer
            return
        body_rate, wheel_rate = state.velocity[0], state.velocity[1]  # z1', z2' [m/s]
        force = 0.0
        if body_rate * (body_rate - wheel_rate) > 0.0:  # a damper can push this way
            force = -self.c_sky * body_rate
        if math.isfinite(force):
            self.force_pub.publish(JointState(header=state.header, name=['actuator'],
                                              effort=[force]))


def main(args=None):
    rclpy.init(args=args)
    node = SkyhookNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
