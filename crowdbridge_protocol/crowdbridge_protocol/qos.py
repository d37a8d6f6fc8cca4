"""The rclpy side of the topic table: QoS profiles and lean-node options."""

from __future__ import annotations

from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .topics import STREAM_DEPTH, Topic

STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
# rclpy's time source takes /clock best effort, depth 1
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)

PROFILES = {'stream': STREAM_QOS, 'clock': CLOCK_QOS}


def profile(topic: Topic) -> QoSProfile:
    """The QoS profile of ``topic``."""
    return PROFILES[topic.qos]


# Nodes of the co-simulation are lean (docs/ros2_notes.md): no parameter
# services, no rosout, no type-description service.  Parameters still come
# from --params-file and -p; they are fixed for a run.
LEAN_NODE = {
    'start_parameter_services': False,
    'enable_rosout': False,
    'parameter_overrides': [Parameter('start_type_description_service', value=False)],
}
