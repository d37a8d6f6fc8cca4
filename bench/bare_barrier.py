"""A bare rclpy lockstep barrier: the baseline the co-simulation is quoted against.

Same message pattern as crowdbridge: the master publishes one
``JointTrajectory`` per step, then a ``rosgraph_msgs/Clock``; each of H host
processes answers with one ``JointState`` carrying N/H names and three float
arrays; the master waits for all H answers, then steps.  With a listener
(the counterpart of the recorder) one more process takes every deck and
foot-force message, serialised, and drops it.  No physics, no bookkeeping,
no file.

With ``--bytes`` the deck state and the replies are written and taken as CDR
bytes with crowdbridge's ``crowdbridge_protocol.codec`` (names encoded once), as
crowdbridge does: its messaging without the walkers' physics and the
bridge's bookkeeping.

    python bare_barrier.py master N H STEPS [--listener] [--bytes]
    python bare_barrier.py host N H INDEX [--bytes]
    python bare_barrier.py listener N H 0
"""

import array
import json
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from crowdbridge_protocol.codec import DeckWriter, ForceBatchWriter, read_deck

QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def master(n, hosts, steps, listener=False, as_bytes=False):
    node = rclpy.create_node('bare_master')
    pub = node.create_publisher(JointTrajectory, '/bare/deck', QOS)
    clock_pub = node.create_publisher(Clock, '/bare/clock', QOS)
    state = {'k': 0, 'got': 0}
    deck = DeckWriter('world', 'deck_lateral')

    def publish():
        if as_bytes:
            stamp_ns = state['k'] * 10_000_000
            pub.publish(deck.encode(stamp_ns, 0.0, 0.0, 0.0))
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
            clock_pub.publish(clock)
            return
        msg = JointTrajectory()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(state['k'] * 10_000_000,
                                                                1_000_000_000)
        msg.joint_names = ['deck_lateral']
        msg.points = [JointTrajectoryPoint(positions=[0.0], velocities=[0.0],
                                           accelerations=[0.0])]
        pub.publish(msg)
        clock = Clock()
        clock.clock = msg.header.stamp
        clock_pub.publish(clock)

    def on_reply(msg):
        state['got'] += 1
        if state['got'] == hosts:
            state['got'] = 0
            state['k'] += 1
            if state['k'] < steps:
                publish()

    sub = node.create_subscription(JointState, '/bare/forces', on_reply, QOS, raw=as_bytes)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    t0 = time.monotonic()
    readers = hosts + (1 if listener else 0)
    while pub.get_subscription_count() < readers or sub.get_publisher_count() < hosts:
        ex.spin_once(timeout_sec=0.05)
    discovery = time.monotonic() - t0
    time.sleep(0.5)
    t0 = time.monotonic()
    publish()
    while state['k'] < steps:
        ex.spin_once(timeout_sec=1.0)
    wall = time.monotonic() - t0
    done = node.create_publisher(JointTrajectory, '/bare/done', QOS)
    end = time.monotonic() + 2
    while time.monotonic() < end:
        done.publish(JointTrajectory())
        ex.spin_once(timeout_sec=0.1)
    print(json.dumps({'steps_per_second': steps / wall, 'discovery_seconds': discovery}))


def host(n, hosts, index, as_bytes=False):
    node = rclpy.create_node(f'bare_host_{index}')
    k = n // hosts + (1 if index < n % hosts else 0)
    names = [f'ped_{index}_{i:04d}' for i in range(k)]
    zeros = array.array('d', bytes(8 * k))
    pub = node.create_publisher(JointState, '/bare/forces', QOS)
    writer = ForceBatchWriter(f'bare_host_{index}')
    writer.set_names(names)

    def on_deck_bytes(data):
        pub.publish(writer.encode(read_deck(data)[0], continuous=zeros, impulsive=zeros,
                                   phase=zeros))

    def on_deck(msg):
        out = JointState()
        out.header.stamp = msg.header.stamp
        out.name = names
        out.position = zeros
        out.velocity = zeros
        out.effort = zeros
        pub.publish(out)

    node.create_subscription(JointTrajectory, '/bare/deck',
                             on_deck_bytes if as_bytes else on_deck, QOS, raw=as_bytes)
    spin_until_done(node)


def listener(n, hosts, index):
    node = rclpy.create_node('bare_listener')

    def take(raw):
        pass                                  # taken and dropped

    node.create_subscription(JointTrajectory, '/bare/deck', take, QOS, raw=True)
    node.create_subscription(JointState, '/bare/forces', take, QOS, raw=True)
    spin_until_done(node)


def spin_until_done(node):
    """Spin ``node`` until the master says it is done."""
    state = {'done': False}
    node.create_subscription(JointTrajectory, '/bare/done',
                             lambda m: state.update(done=True), QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    while not state['done']:
        ex.spin_once(timeout_sec=0.1)


if __name__ == '__main__':
    rclpy.init()
    role, a, b, c = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    as_bytes = '--bytes' in sys.argv
    if role == 'master':
        master(a, b, c, listener='--listener' in sys.argv, as_bytes=as_bytes)
    elif role == 'host':
        host(a, b, c, as_bytes=as_bytes)
    else:
        listener(a, b, c)
    rclpy.try_shutdown()
