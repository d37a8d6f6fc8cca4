"""A pedestrian host: one process carrying K walker nodes over ROS 2.

Each walker is its own lean node (``/crowd/ped_0000`` ...) that declares its
own parameters (read from the ``--params-file`` of the process, like any ROS
node).  The host node (``/crowd/host_000``) gathers them into one array-based
:class:`~pedestrian_node.models.CrowdModel`, and for each deck state on
``/bridge/deck`` answers with one batched ``sensor_msgs/JointState`` on
``/crowd/foot_forces`` carrying every active walker's foot force: one message
per host per step keeps the barrier cost independent of the crowd size
(``shared/docs/ros2_notes.md``).  Both the deck state and the reply travel as
CDR bytes (:mod:`bridge_node.cdr`): the reply's name list is encoded once
per join or leave, not every step.

The host ends by itself when the bridge publishes ``finished`` on
``/crowd/events``, and on SIGINT or SIGTERM.
"""

from __future__ import annotations

import math
import signal
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from bridge_node import protocol
from bridge_node.cdr import BatchWriter, read_deck
from bridge_node.spinning import SubscriptionSpinner

from .models import DeckSample, model_class

NEVER = -1.0  # leave_time of a walker that stays to the end


class HostError(ValueError):
    """A host or walker parameter is wrong."""


class WalkerNode(Node):
    """One pedestrian: a lean node that owns its parameters."""

    def __init__(self, name: str, model, context=None):
        super().__init__(name, namespace=protocol.CROWD_NAMESPACE, context=context,
                         **protocol.LEAN_NODE)
        self.values = {}
        for spec in model.all_parameters():
            if spec.default is None:
                self.declare_parameter(spec.name, Parameter.Type.DOUBLE)
            else:
                default = NEVER if spec.name == 'leave_time' else spec.default
                self.declare_parameter(spec.name, float(default))
            try:
                value = self.get_parameter(spec.name).value
            except ParameterUninitializedException:
                value = None
            if value is None:
                raise HostError(f'walker {name}: parameter {spec.name} ({spec.unit}) is not set')
            if spec.name == 'leave_time' and value == NEVER:
                self.values[spec.name] = math.inf
                continue
            try:
                self.values[spec.name] = spec.check(value, f'walker {name}')
            except ValueError as exc:
                raise HostError(str(exc)) from None


class HostNode(Node):
    """Carries the walkers of this process and answers the bridge for them."""

    def __init__(self):
        super().__init__('host', namespace=protocol.CROWD_NAMESPACE, **protocol.LEAN_NODE)
        self.declare_parameter('walkers', Parameter.Type.STRING_ARRAY)
        self.declare_parameter('model', 'oscillator')
        self.declare_parameter('coupling_step', 0.01)
        self.declare_parameter('deck_natural_frequency', 0.0)
        self.declare_parameter('expected_force_subscribers', 1)
        self.declare_parameter('discovery_timeout', 120.0)
        try:
            names = list(self.get_parameter('walkers').value or [])
        except ParameterUninitializedException:
            names = []
        if not names:
            raise HostError(f'{self.get_fully_qualified_name()}: parameter walkers is empty')
        try:
            self.model_cls = model_class(self.get_parameter('model').value)
        except ValueError as exc:
            raise HostError(str(exc)) from None
        h = self.get_parameter('coupling_step').value
        if not (math.isfinite(h) and h > 0):
            raise HostError(f'coupling_step must be > 0 s, got {h!r}')
        w0 = self.get_parameter('deck_natural_frequency').value
        if not (math.isfinite(w0) and w0 > 0):
            raise HostError(f'deck_natural_frequency must be > 0 rad/s, got {w0!r}')
        self.h = round(h * 1e9) * 1e-9
        self.expected_subscribers = int(self.get_parameter('expected_force_subscribers').value)
        self.discovery_timeout = float(self.get_parameter('discovery_timeout').value)

        self.walker_nodes = [WalkerNode(n, self.model_cls, context=self.context) for n in names]
        self.names = names
        values = {spec.name: np.array([w.values[spec.name] for w in self.walker_nodes])
                  for spec in self.model_cls.all_parameters()}
        self.join_ns = np.round(values['join_time'] * 1e9).astype(np.int64)
        leave = values['leave_time']
        finite = np.where(np.isinf(leave), 0.0, leave)
        self.leave_ns = np.where(np.isinf(leave), 2 ** 62, np.round(finite * 1e9)).astype(np.int64)
        self.model = self.model_cls(values, w0)

        self.force_pub = self.create_publisher(JointState, protocol.FOOT_FORCES.name,
                                               protocol.FOOT_FORCES.qos_profile)
        self.deck_sub = self.create_subscription(JointTrajectory, protocol.DECK.name,
                                                 self._on_deck, protocol.DECK.qos_profile,
                                                 raw=True)
        self.events_sub = self.create_subscription(DiagnosticArray, protocol.EVENTS.name,
                                                   self._on_events, protocol.EVENTS.qos_profile)
        self.finished = False
        self.last_t_ns = -1
        self._active = None
        self._reply = BatchWriter(self.get_name())   # name bytes kept between steps

    def _wait_for_subscribers(self):
        """Do not send the first reply before the bridge (and recorder) match us."""
        start = time.monotonic()
        while self.force_pub.get_subscription_count() < self.expected_subscribers:
            if time.monotonic() - start > self.discovery_timeout:
                raise HostError('the bridge never subscribed to our foot forces')
            time.sleep(0.01)

    def _on_deck(self, data: bytes):
        state = read_deck(data)
        if state is None or state[0] <= self.last_t_ns:
            return
        t_ns, y, v, a = state
        if self.last_t_ns < 0:
            self._wait_for_subscribers()
        elif t_ns - self.last_t_ns != round(self.h * 1e9):
            self.get_logger().warn(
                f'deck step {(t_ns - self.last_t_ns) * 1e-9:g} s differs from coupling_step '
                f'{self.h:g} s', once=True)
        self.last_t_ns = t_ns
        deck = DeckSample(t_ns * 1e-9, y, v, a)
        active = (self.join_ns <= t_ns) & (t_ns < self.leave_ns)
        reply = self.model.step(deck, self.h, active)
        if not active.any():
            return
        out = self._reply
        if self._active is None or not np.array_equal(active, self._active):
            # someone joined or left: new name list (everyone: no index copies)
            self._active = active
            everyone = bool(active.all())
            self._active_idx = slice(None) if everyone else np.flatnonzero(active)
            out.set_names(self.names if everyone else [self.names[i] for i in self._active_idx])
        idx = self._active_idx
        self.force_pub.publish(out.encode(t_ns, reply.phase[idx], reply.impulsive[idx],
                                          reply.continuous[idx]))

    def _on_events(self, msg: DiagnosticArray):
        if any(s.name == '/bridge' and s.message == protocol.EVENT_FINISHED for s in msg.status):
            self.finished = True


def main(argv=None):
    """Entry script ``pedestrian_node``: one host process."""
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = {'requested': False}

    def request_stop(signum, frame):
        stop['requested'] = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        host = HostNode()
    except HostError as exc:
        print(f'pedestrian_node: error: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SubscriptionSpinner(host.context, [host.deck_sub, host.events_sub])
    rc = 0
    try:
        while not (host.finished or stop['requested']):
            executor.spin_once(timeout_sec=0.1)
    except HostError as exc:
        print(f'pedestrian_node: error: {exc}', file=sys.stderr)
        rc = 3
    for w in host.walker_nodes:
        w.destroy_node()
    host.destroy_node()
    rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
