"""The co-simulation's wire contract: topics, types, QoS and message layout.

Every node imports its topic names and QoS from here, and ``msgs_doc/`` has
one page per entry of :data:`TOPICS` (a test checks the two agree).

All topics are SI and REP 103 (x forward, y left, z up).  The deck's lateral
degree of freedom is ``y``; a positive foot force pushes the deck to the left.
Time on every topic is simulation time, as integer nanoseconds in
``header.stamp``: step ``k`` starts at ``k * h``.
"""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

DECK_JOINT = 'deck_lateral'
CROWD_NAMESPACE = 'crowd'
BRIDGE_NODE_NAME = 'bridge'

# Depth that holds every message of many steps: N writers answering at the
# same instant into one reader lose samples with a short history, even
# RELIABLE (see shared ros2_notes.md, "Queue depth").
STREAM_DEPTH = 5000

STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class Topic:
    """One row of the topic table."""

    name: str
    type: str          # ROS interface name, e.g. 'sensor_msgs/msg/JointState'
    qos: str           # 'stream' or 'clock'
    publisher: str
    subscribers: str
    recorded: bool

    @property
    def qos_profile(self) -> QoSProfile:
        return STREAM_QOS if self.qos == 'stream' else CLOCK_QOS


CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock', 'clock',
              '/bridge', 'every node (use_sim_time)', recorded=False)
DECK = Topic('/bridge/deck', 'trajectory_msgs/msg/JointTrajectory', 'stream',
             '/bridge', 'pedestrian hosts, foreign walkers, crowd_recorder', recorded=True)
FOOT_FORCES = Topic('/crowd/foot_forces', 'sensor_msgs/msg/JointState', 'stream',
                    'pedestrian hosts (one message per host per step)',
                    '/bridge, crowd_recorder', recorded=True)
FOOT_FORCE = Topic('/crowd/foot_force', 'geometry_msgs/msg/WrenchStamped', 'stream',
                   'foreign walkers (one message per walker per step)',
                   '/bridge, crowd_recorder', recorded=True)
EVENTS = Topic('/crowd/events', 'diagnostic_msgs/msg/DiagnosticArray', 'stream',
               '/bridge', 'crowd_recorder, crowdbridge run', recorded=True)

TOPICS = (CLOCK, DECK, FOOT_FORCES, FOOT_FORCE, EVENTS)

# Event names on /crowd/events (DiagnosticStatus.message).
EVENT_STARTED = 'started'
EVENT_JOINED = 'joined'
EVENT_LEFT = 'left'
EVENT_LOST = 'lost'
EVENT_FINISHED = 'finished'


# Nodes of the co-simulation are lean (shared/docs/ros2_notes.md): no parameter
# services, no rosout, no type-description service.  Parameters still come
# from --params-file and -p; they are fixed for a run.
LEAN_NODE = {
    'start_parameter_services': False,
    'enable_rosout': False,
    'parameter_overrides': [Parameter('start_type_description_service', value=False)],
}


def walker_name(index: int) -> str:
    """Node name of walker ``index`` (``ped_0000``), inside ``/crowd``."""
    return f'ped_{index:04d}'


def host_name(index: int) -> str:
    """Node name of walker host ``index`` (``host_000``), inside ``/crowd``."""
    return f'host_{index:03d}'


def stamp_to_ns(stamp) -> int:
    """``builtin_interfaces/Time`` to integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_stamp(ns: int, stamp) -> None:
    """Fill ``builtin_interfaces/Time`` ``stamp`` from integer nanoseconds."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def message_class(type_name: str):
    """Import the rclpy message class for 'pkg/msg/Name'."""
    import importlib
    pkg, _, cls = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), cls)
