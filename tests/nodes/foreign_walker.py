"""A walker of one's own, written from msgs_doc/ alone (no crowdbridge imports).

    python foreign_walker.py NAME FORCE_N

Answers every deck state on /bridge/deck with a constant lateral foot force
on /crowd/foot_force, ends on the bridge's `finished` event and leaves once
nobody reads its topic any more (msgs_doc/README.md, "A walker of your own").
"""

import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory

STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)


def main():
    name, force = sys.argv[1], float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node(name, namespace='/crowd')
    pub = node.create_publisher(WrenchStamped, '/crowd/foot_force', STREAM)
    finished = []

    def on_deck(msg):
        reply = WrenchStamped()
        reply.header.stamp = msg.header.stamp          # the t_k answered
        reply.header.frame_id = name
        reply.wrench.force.y = force                   # N, continuous
        reply.wrench.torque.y = 0.0                    # N, impulsive part
        pub.publish(reply)

    def on_events(msg):
        if any(s.name == '/bridge' and s.message == 'finished' for s in msg.status):
            finished.append(True)

    subs = [node.create_subscription(JointTrajectory, '/bridge/deck', on_deck, STREAM),
            node.create_subscription(DiagnosticArray, '/crowd/events', on_events, STREAM)]
    while rclpy.ok() and not finished:
        rclpy.spin_once(node, timeout_sec=0.1)
    for sub in subs:
        node.destroy_subscription(sub)
    end = time.monotonic() + 10.0
    while pub.get_subscription_count() and time.monotonic() < end:
        time.sleep(0.01)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
