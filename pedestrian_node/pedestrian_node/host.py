"""A pedestrian host: one process carrying K walker nodes over ROS 2.

Each walker is its own lean node (``/crowd/ped_0000`` ...) that declares its
own parameters, their values from its section of the ``--params-file`` of the
process, handed to it as a component container hands them to its components
(:class:`~crowdbridge_protocol.node_parameters.ParameterFiles`: rcl would
copy the whole file for every node).  The host node (``/crowd/host_000``)
gathers them into one array-based :class:`~pedestrian_node.models.CrowdModel` inside a
:class:`~pedestrian_node.crowd_host.CrowdHost` (the step itself), and moves
bytes: each deck state on ``/bridge/deck`` in, one batched
``sensor_msgs/JointState`` on ``/crowd/foot_forces`` out, carrying every
active walker's foot force.  One message per host per step keeps the
barrier cost independent of the crowd size (``docs/ros2_notes.md``).  Both
travel as CDR bytes (:mod:`crowdbridge_protocol.codec`): the reply's name
list is encoded once per join or leave, not every step.

The host ends by itself when the bridge publishes ``finished`` on
``/crowd/events``, and on SIGINT or SIGTERM.  Exit codes: 0; 2 a host or
walker parameter is wrong; 3 the bridge never subscribed.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from crowdbridge_protocol import qos, scene, topics
from crowdbridge_protocol.codec import (
    ForceBatchWriter,
    encode_marker_array,
    encode_table,
    read_deck,
    read_deck_modes,
)
from crowdbridge_protocol.deck_motion import DeckSample, amplitude_and_phase
from crowdbridge_protocol.node_parameters import ParameterFiles, declare, params_files
from crowdbridge_protocol.parameters import ParameterError
from crowdbridge_protocol.span import Span, SpanError, crossings_from
from crowdbridge_protocol.spinning import StopRequest, SubscriptionSpinner, leave_after_readers

from .crowd_host import CrowdHost
from .gait.compiled_code import kernels_setting
from .models import model_class
from .parameters import HOST_PARAMETERS, REOPTIMISE_PARAMETERS

EXIT_OK = 0
EXIT_BAD_PARAMETER = 2
EXIT_DISCOVERY = 3


class WalkerNode(qos.WithoutParameterEvents, Node):
    """One pedestrian: a lean node that owns its parameters (and publishes none of their events).

    Created as a component container creates its nodes: without the
    process's global arguments, with its section of the parameter files as
    overrides (``ParameterFiles``; rcl would copy the whole file per node).
    """

    def __init__(self, name: str, model, files: ParameterFiles, context=None):
        lean = dict(qos.LEAN_NODE)
        overrides = lean.pop('parameter_overrides') + files.overrides(
            f'/{topics.CROWD_NAMESPACE}/{name}')
        super().__init__(name, namespace=topics.CROWD_NAMESPACE, context=context,
                         use_global_arguments=False, parameter_overrides=overrides, **lean)
        self.values = declare(self, model.all_parameters(), where=f'walker {name}: ',
                              defaults={'leave_time': topics.STAYS})


class HostNode(Node):
    """DDS in and out of a :class:`CrowdHost`."""

    def __init__(self, files: ParameterFiles):
        super().__init__('host', namespace=topics.CROWD_NAMESPACE, **qos.LEAN_NODE)
        p = declare(self, HOST_PARAMETERS, where=f'{self.get_fully_qualified_name()}: ')
        names = p['walkers']
        if not names:
            raise ParameterError(f'{self.get_fully_qualified_name()}: parameter walkers is empty')
        try:
            model_cls = model_class(p['model'])
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
        self.expected_subscribers = p['expected_force_subscribers']
        self.discovery_timeout = p['discovery_timeout']
        self.walker_nodes = [WalkerNode(n, model_cls, files, context=self.context)
                             for n in names]
        values = {name: np.array([w.values[name] for w in self.walker_nodes])
                  for name in model_cls.all_parameters()}
        model = model_cls(values, p['deck_natural_frequency'], p['deck_sway_frequency'] or None,
                          host={spec.name: p[spec.name] for spec in REOPTIMISE_PARAMETERS})
        try:
            span = Span.from_parameters(p)
            crossings = crossings_from(p, values['join_time'])
        except SpanError as exc:
            raise ParameterError(f'{self.get_fully_qualified_name()}: {exc}') from None
        refusal = (model_cls.span_refusal(values) if span is not None and not span.is_point
                   else None)
        if refusal:
            raise ParameterError(f'{self.get_fully_qualified_name()}: {refusal}')
        self.crowd = CrowdHost(names, model,
                               values['join_time'], values['leave_time'],
                               topics.to_ns(p['coupling_step']), span, crossings)
        self._read_deck = read_deck if self.crowd.span is None else read_deck_modes

        self.force_pub = self.create_publisher(
            JointState, topics.FOOT_FORCES.name, qos.profile(topics.FOOT_FORCES),
            event_callbacks=self._qos_events(topics.FOOT_FORCES)[1])
        self.deck_sub = self.create_subscription(
            JointTrajectory, topics.DECK.name, self._on_deck, qos.profile(topics.DECK),
            raw=True, event_callbacks=self._qos_events(topics.DECK)[0])
        self.events_sub = None       # subscribed last: it tells the bridge we are ready
        # falls (biped walkers) and completed strides, for the recording
        self.events_pub = self.create_publisher(DiagnosticArray, topics.EVENTS.name,
                                                qos.profile(topics.EVENTS))
        self.strides_pub = self.create_publisher(JointTrajectory, topics.STRIDES.name,
                                                 qos.profile(topics.STRIDES))
        self.deck_natural_frequency = p['deck_natural_frequency']
        # the 3D scene: this host's walkers, every scene_rate (simulated)
        self.scene_pub = self.create_publisher(MarkerArray, topics.SCENE.name,
                                               qos.profile(topics.SCENE))
        self.scene_every_ns = scene.scene_interval_ns(p['scene_rate'])
        self.next_scene_ns = 0
        self.walker_numbers = np.array([scene.walker_number(n) for n in names])
        self.finished = False
        self._reply = ForceBatchWriter(self.get_name())   # name bytes kept between steps

    def _qos_events(self, topic):
        """An endpoint whose QoS does not match ours says so at once, one line."""
        return qos.incompatible_qos_callbacks(self.get_fully_qualified_name(), topic)

    def connected(self) -> bool:
        """Our side of every match: the bridge's deck, the bridge (and recorder) on our topics."""
        recorder = max(self.expected_subscribers - 1, 0)     # beside the bridge
        return (self.deck_sub.get_publisher_count() >= 1
                and self.force_pub.get_subscription_count() >= self.expected_subscribers
                and self.strides_pub.get_subscription_count() >= recorder
                and self.events_pub.get_subscription_count() >= recorder)

    def wait_until_ready(self, stop) -> bool:
        """Wait for our side of discovery, then announce it by subscribing to /crowd/events.

        DDS matches a writer and a reader from each side on its own, so the
        bridge's count of deck readers can include us before our reader has
        matched its writer.  The bridge starts only when /crowd/events has
        every host and the recorder as readers, and we create that reader
        last: by then the first deck state reaches us as it is sent, and our
        first reply reaches the bridge and the recorder.
        """
        start = time.monotonic()
        while not self.connected():
            if stop() or time.monotonic() - start > self.discovery_timeout:
                return False
            time.sleep(0.01)
        self.events_sub = self.create_subscription(DiagnosticArray, topics.EVENTS.name,
                                                   self._on_events, qos.profile(topics.EVENTS))
        return True

    def _on_deck(self, data: bytes):
        state = self._read_deck(data)
        if state is None:
            return
        irregular = self.crowd.irregular_steps
        reply = self.crowd.step(DeckSample(*state))
        if self.crowd.irregular_steps > irregular:
            self.get_logger().warn(f'deck states are not {self.crowd.h:g} s apart '
                                   '(coupling_step differs from the bridge\'s?)', once=True)
        if reply is None:
            return
        if reply.names_changed:
            self._reply.set_names(reply.names)
        self.force_pub.publish(self._reply.encode(
            reply.t_ns, continuous=reply.continuous, impulsive=reply.impulsive,
            phase=reply.phase))
        if reply.strides:
            self.strides_pub.publish(stride_message(reply.t_ns, self.get_name(), reply.strides))
        if reply.falls:
            self.events_pub.publish(fall_message(reply.t_ns, reply.falls, state,
                                                 self.deck_natural_frequency))
        if reply.switches:
            self.events_pub.publish(switch_message(reply.t_ns, reply.switches))
        if self.scene_every_ns and reply.t_ns >= self.next_scene_ns:
            self.next_scene_ns = reply.t_ns + self.scene_every_ns
            self._publish_scene(reply.t_ns)
        if reply.resolves:
            for key, status, _seconds, detail in reply.resolves:
                if status == 'failed':
                    self.get_logger().warn(f'exact re-solve at amplitude {key[0]:.4f}, stride '
                                           f'frequency {key[1]:.4f} failed ({detail}); its '
                                           'walkers stay on the atlas\'s gait')
            self.events_pub.publish(resolve_message(reply.t_ns, self.get_name(),
                                                    reply.resolves))

    def _publish_scene(self, t_ns: int) -> None:
        geometry = self.crowd.model.scene()
        if geometry is None:
            return
        on = geometry['started'] & self.crowd.active_mask()
        at = None
        if self.crowd.crossings is not None:      # on a span: where the crossings put them
            c = self.crowd.crossings
            at = (np.clip(c.at(t_ns * 1e-9)[on], 0.0, self.crowd.span.length), c.lane[on])
        body, foot = scene.place(self.walker_numbers[on], geometry['body_x'][on],
                                 geometry['body_lateral'][on], geometry['body_height'][on],
                                 geometry['foot_x'][on], geometry['foot_lateral'][on], at)
        colour = scene.phase_colour(geometry['phase'][on], geometry['fallen'][on])
        self.scene_pub.publish(encode_marker_array(
            t_ns, 'world', scene.walker_markers(self.get_name(), body, foot, colour,
                                                geometry['fallen'][on])))

    def _on_events(self, msg: DiagnosticArray):
        if topics.run_finished(msg):
            self.finished = True


def stride_message(t_ns: int, host: str, strides) -> bytes:
    """Completed strides as a serialised table: ``joint_names`` the walkers, ``points[j]`` field j.

    ``points[j].positions[i]`` is ``topics.STRIDE_FIELDS[j]`` of walker
    ``joint_names[i]`` (msgs_doc/crowd__strides.md).
    """
    names = [name for name, _ in strides]
    table = np.array([row for _, row in strides], dtype=float)
    return encode_table(t_ns, host, names, table.reshape(len(names), len(topics.STRIDE_FIELDS)))


def fall_message(t_ns: int, falls, deck_state, deck_natural_frequency) -> DiagnosticArray:
    """``fell`` events on /crowd/events: who, why, and the deck's state then."""
    _, y, v, _ = deck_state
    y, v = float(np.ravel(y)[0]), float(np.ravel(v)[0])   # a span's: its first mode
    amplitude, _ = amplitude_and_phase(y, v, deck_natural_frequency)
    msg = DiagnosticArray()
    topics.ns_to_stamp(t_ns, msg.header.stamp)
    for name, why in falls:
        status = DiagnosticStatus(level=DiagnosticStatus.WARN, name=f'/crowd/{name}',
                                  message=topics.EVENT_FELL)
        status.values = [KeyValue(key='time', value=repr(t_ns * 1e-9)),
                         KeyValue(key='reason', value=why),
                         KeyValue(key='deck_displacement_m', value=repr(float(y))),
                         KeyValue(key='deck_amplitude_m', value=repr(float(amplitude)))]
        msg.status.append(status)
    return msg


def switch_message(t_ns: int, switches) -> DiagnosticArray:
    """``gait_switch`` events on /crowd/events: a re-optimising walker chose a new gait."""
    msg = DiagnosticArray()
    topics.ns_to_stamp(t_ns, msg.header.stamp)
    for name, to, amplitude, frequency in switches:
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=f'/crowd/{name}',
                                  message=topics.EVENT_GAIT_SWITCH)
        status.values = [KeyValue(key='time', value=repr(t_ns * 1e-9)),
                         KeyValue(key='to', value=to),
                         KeyValue(key='amplitude', value=repr(float(amplitude))),
                         KeyValue(key='stride_frequency', value=repr(float(frequency)))]
        msg.status.append(status)
    return msg


def resolve_message(t_ns: int, host: str, resolves) -> DiagnosticArray:
    """``gait_resolve`` events on /crowd/events: a host's exact re-solves that ended."""
    msg = DiagnosticArray()
    topics.ns_to_stamp(t_ns, msg.header.stamp)
    for (amplitude, frequency), status, seconds, detail in resolves:
        level = DiagnosticStatus.WARN if status in ('failed', 'late') else DiagnosticStatus.OK
        s = DiagnosticStatus(level=level, name=f'/crowd/{host}', message=topics.EVENT_RESOLVE)
        s.values = [KeyValue(key='time', value=repr(t_ns * 1e-9)),
                    KeyValue(key='status', value=status),
                    KeyValue(key='amplitude', value=repr(float(amplitude))),
                    KeyValue(key='stride_frequency', value=repr(float(frequency))),
                    KeyValue(key='seconds', value=repr(float(seconds))),
                    KeyValue(key='detail', value=detail)]
        msg.status.append(s)
    return msg


def main(argv=None):
    """Entry script ``pedestrian_node``: one host process."""
    try:
        kernels_setting()
    except ValueError as exc:
        print(f'pedestrian_node: error: {exc}', file=sys.stderr)
        return EXIT_BAD_PARAMETER
    qos.use_fastdds_profile()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    try:
        host = HostNode(ParameterFiles(params_files(sys.argv if argv is None else argv)))
    except ParameterError as exc:
        print(f'pedestrian_node: error: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETER
    rc = EXIT_OK
    if not host.wait_until_ready(lambda: stop.requested):
        if not stop.requested:
            print(f'pedestrian_node: error: the bridge (and recorder) were not connected '
                  f'within {host.discovery_timeout:g} s', file=sys.stderr)
            rc = EXIT_DISCOVERY
    else:
        executor = SubscriptionSpinner(host.context, [host.deck_sub, host.events_sub],
                                       [host.deck_sub, host.force_pub])
        while not (host.finished or stop.requested):
            executor.spin_once(timeout_sec=0.1)
        executor = None      # its wait set holds the subscriptions about to be destroyed
        leave_after_readers(host, [host.deck_sub, host.events_sub],
                            [host.force_pub, host.strides_pub, host.events_pub,
                             host.scene_pub])
    host.crowd.model.close()
    for w in host.walker_nodes:
        w.destroy_node()
    host.destroy_node()
    rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
