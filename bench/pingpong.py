"""Two-process rclpy ping-pong: the ceiling a lock-step loop over DDS can reach on this machine.

Run as two processes, ``--role echo`` and ``--role ping``; the pinger prints round trips/s as JSON.
The message is a ``std_msgs/Float64MultiArray`` of 8 doubles on reliable QoS. ``--style``:
``waitset`` takes raw CDR through one reusable rclpy wait set, blocking for each message (the
baseline); ``spinner`` uses the nodes' own spin loop (qc_common.spin.LockstepSpinner, polling
as the plant and controller do); ``events`` the nodes' fallback where rclpy lacks a private
name the spinner needs (qc_common.spin.ExecutorSpinner: rclpy.experimental.EventsExecutor, raw
CDR); ``executor`` the stock SingleThreadedExecutor with message objects.
"""

import argparse
import json
import os
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray

from qc_common import rclpy_private
from qc_common.node_main import CRITICAL_PATH_POLL_SEC
from qc_common.qos import STREAM_QOS
from qc_common.spin import ExecutorSpinner, LockstepSpinner, make_hot_group

PING, PONG = 'bench_ping', 'bench_pong'


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--role', choices=('ping', 'echo'), required=True)
    parser.add_argument('--style', choices=('waitset', 'spinner', 'events', 'executor'),
                        required=True)
    parser.add_argument('--round-trips', type=int, default=20000)
    parser.add_argument('--warmup', type=int, default=1000)
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init()
    node = rclpy.create_node(f'bench_{args.role}_{os.getpid()}')
    hot_group = make_hot_group()
    incoming = PONG if args.role == 'ping' else PING
    outgoing = PING if args.role == 'ping' else PONG
    raw = args.style != 'executor'
    pub = node.create_publisher(Float64MultiArray, outgoing, STREAM_QOS)
    received = []

    if args.role == 'echo':
        def on_message(msg):
            pub.publish(msg)
    else:
        def on_message(msg):
            received.append(1)
    sub = node.create_subscription(Float64MultiArray, incoming, on_message, STREAM_QOS,
                                   raw=raw, callback_group=hot_group)
    message = Float64MultiArray(data=[float(i) for i in range(8)])
    payload = serialize_message(message) if raw else message

    if args.style == 'waitset':
        wait_set = rclpy_private.wait_set(1, 0, 0, 0, node.context)

        def spin_some():
            wait_set.clear_entities()
            wait_set.add_subscription(sub.handle)
            wait_set.wait(100_000_000)
            while True:
                taken = sub.handle.take_message(Float64MultiArray, True)
                if taken is None:
                    return
                on_message(taken[0])
    elif args.style in ('spinner', 'events'):
        spinner = (LockstepSpinner if args.style == 'spinner' else ExecutorSpinner)(
            node, hot_group, CRITICAL_PATH_POLL_SEC)

        def spin_some():
            spinner.spin_some(0.1)
    else:
        executor = SingleThreadedExecutor()
        executor.add_node(node)

        def spin_some():
            executor.spin_once(timeout_sec=0.1)

    try:
        if args.role == 'echo':
            while rclpy.ok():
                spin_some()
            return
        deadline = time.monotonic() + 30.0
        while (pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1) \
                and time.monotonic() < deadline:
            time.sleep(0.01)
        for count in (args.warmup, args.round_trips):
            received.clear()
            start = time.perf_counter()
            for _ in range(count):
                done = len(received) + 1
                pub.publish(payload)
                while len(received) < done:
                    spin_some()
            elapsed = time.perf_counter() - start
        print(json.dumps({'style': args.style, 'round_trips': args.round_trips,
                          'seconds': elapsed, 'round_trips_per_s': args.round_trips / elapsed}))
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
