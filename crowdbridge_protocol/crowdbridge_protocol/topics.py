"""Topics, node names, events and simulation time: the contract in plain Python.

Every node takes its topic names from :data:`TOPICS`, and ``msgs_doc/`` has one
page per entry (a test checks the two agree).  The QoS profiles that go with
the ``qos`` names here are rclpy objects, in :mod:`.qos`.

All topics are SI and REP 103 (x forward, y left, z up).  The deck's lateral
degree of freedom is ``y``; a positive foot force pushes the deck to the left.
Time on every topic is simulation time, as integer nanoseconds in
``header.stamp``: step ``k`` starts at ``k * h``.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass

DECK_JOINT = 'deck_lateral'
DECK_FRAME = 'world'


def mode_joint(index: int) -> str:
    """The deck message's joint of lateral mode ``index`` (0-based): ``mode_1``, ..."""
    return f'mode_{index + 1}'


CROWD_NAMESPACE = 'crowd'
BRIDGE_NODE_NAME = 'bridge'
RECORDER_NODE_NAME = 'crowd_recorder'
#: wall-clock seconds between the recorder's bursts of taking what queued (its
#: ``take_interval``; 0: it wakes for every message): see crowdbridge_bringup.recorder
RECORDER_TAKE_INTERVAL = 0.005

# Depth that holds every message of many steps: N writers answering at the
# same instant into one reader lose samples with a short history, even
# RELIABLE (docs/ros2_notes.md, "Queue depth").
STREAM_DEPTH = 5000
SCENE_DEPTH = 1000      # frames of the 3D scene a writer keeps for a slow reader (50 s at 20 Hz)


@dataclass(frozen=True)
class Topic:
    """One row of the topic table."""

    name: str
    type: str          # ROS interface name, e.g. 'sensor_msgs/msg/JointState'
    qos: str           # 'stream' or 'clock' (profiles in crowdbridge_protocol.qos)
    publisher: str
    subscribers: str
    recorded: bool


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
               '/bridge (run, joins, leaves, losses), pedestrian hosts (falls)',
               'crowd_recorder, pedestrian hosts', recorded=True)
STRIDES = Topic('/crowd/strides', 'trajectory_msgs/msg/JointTrajectory', 'stream',
                'pedestrian hosts of biped walkers (one message per host per step in which '
                'a walker completed a stride)', 'crowd_recorder', recorded=True)

SCENE = Topic('/crowd/scene', 'visualization_msgs/msg/MarkerArray', 'scene',
              '/bridge (the deck and its trace), pedestrian hosts of biped walkers (their '
              'walkers), at scene_rate (simulated)', 'crowd_recorder, Foxglove', recorded=True)

ORDER = Topic('/crowd/order', 'sensor_msgs/msg/JointState', 'stream',
              '/bridge, with each scene frame (scene_rate)', 'crowd_recorder, crowd_live',
              recorded=True)

TOPICS = (CLOCK, DECK, FOOT_FORCES, FOOT_FORCE, EVENTS, STRIDES, SCENE, ORDER)

#: the statistics of a completed stride on /crowd/strides, one trajectory point each,
#: in this order (non-dimensional: the walker's mass, leg length and sqrt(l/g))
STRIDE_FIELDS = ('stride_time', 'stride_length', 'step_width', 'cost_of_transport',
                 'resting', 'stance_work', 'stance_force', 'swing', 'deck_phase')

# Event names on /crowd/events (DiagnosticStatus.message).
EVENT_STARTED = 'started'
EVENT_JOINED = 'joined'
EVENT_LEFT = 'left'
EVENT_LOST = 'lost'
EVENT_REJECTED = 'rejected'     # a walker's answer broke an answer rule: not used from then on
EVENT_IGNORED = 'ignored'       # an answer on the wrong channel: not used, counted
EVENT_DECK_FAILED = 'deck_failed'   # the deck would have become non-finite: the run stopped
EVENT_FELL = 'fell'
EVENT_GAIT_SWITCH = 'gait_switch'
EVENT_RESOLVE = 'gait_resolve'
EVENT_FINISHED = 'finished'


def run_finished(events) -> bool:
    """Whether a /crowd/events message (a DiagnosticArray) holds the bridge's ``finished``."""
    return any(s.name == '/bridge' and s.message == EVENT_FINISHED for s in events.status)


def walker_name(index: int) -> str:
    """Node name of walker ``index`` (``ped_0000``, ``ped_10000``), inside ``/crowd``."""
    return f'ped_{index:04d}'


def roster_order(name: str) -> tuple:
    """Sort key of walker names in roster order (``ped_9999`` before ``ped_10000``)."""
    return (len(name), name)


def host_name(index: int) -> str:
    """Node name of walker host ``index`` (``host_000``), inside ``/crowd``."""
    return f'host_{index:03d}'


# -- simulation time ---------------------------------------------------------
#: ``leave_time`` (s) of a walker that stays to the end, in parameter files:
#: ROS parameters have no infinity that every parser reads.
STAYS = -1.0
#: a time (ns) later than any run: when a walker that stays leaves
NEVER_NS = 2 ** 62


def to_ns(seconds: float) -> int:
    """Simulation time in s to integer ns, rounded: every node rounds the same way."""
    return round(seconds * 1e9)


def leave_ns(leave_time: float) -> int:
    """A ``leave_time`` (s; :data:`STAYS` or inf: stays) as ns."""
    if leave_time == STAYS or math.isinf(leave_time):
        return NEVER_NS
    return to_ns(leave_time)


def stamp_to_ns(stamp) -> int:
    """``builtin_interfaces/Time`` to integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_stamp(ns: int, stamp) -> None:
    """Fill ``builtin_interfaces/Time`` ``stamp`` from integer nanoseconds."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


def message_class(type_name: str):
    """The rclpy message class of 'pkg/msg/Name' (imports the message package)."""
    pkg, _, cls = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), cls)
