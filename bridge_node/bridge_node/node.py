"""The ``/bridge`` node: carries a :class:`~.master.DeckMaster` over ROS 2.

It moves bytes between DDS and the core (``master.py`` has the step
sequence): the deck state out on ``/bridge/deck`` (then ``/clock``), the
walkers' replies in from ``/crowd/foot_forces`` (batched per host) and
``/crowd/foot_force`` (per walker), events out on ``/crowd/events``.  What
only a node can know it decides here: when DDS discovery is complete, and
when a silent walker has been silent for ``loss_timeout`` wall-clock
seconds (then the core declares it lost).

Standard output carries two kinds of machine-readable lines for the
``crowdbridge run`` launcher: ``PROGRESS <t> <duration> <walkers on the deck>
<people per m^2>`` (the density 0 on a deck without geometry) and, at the
end, ``SUMMARY <json>``.  Exit codes: 0, 2 a parameter is wrong, 3 discovery
did not complete or the deck would have become non-finite (the run stops
there).
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from crowdbridge_protocol import qos, topics
from crowdbridge_protocol.codec import DeckWriter, ForceBatchReader, read_foot_force
from crowdbridge_protocol.deck_motion import DeckSample
from crowdbridge_protocol.node_parameters import declare
from crowdbridge_protocol.order import PhaseSum
from crowdbridge_protocol.parameters import ParameterError
from crowdbridge_protocol.scene import DeckScene
from crowdbridge_protocol.span import Span, SpanError, crossings_from
from crowdbridge_protocol.spinning import StopRequest, SubscriptionSpinner, leave_after_readers

from .deck import DeckParameters
from .master import DeckMaster, Event, motion_from, roster_from, rules_from
from .parameters import BRIDGE_PARAMETERS

EXIT_OK = 0
#: wall-clock seconds between two lines saying what discovery still waits for
WAITING_LINE_S = 5.0
EXIT_BAD_PARAMETER = 2
EXIT_DISCOVERY = 3

_LEVEL = {topics.EVENT_LOST: DiagnosticStatus.ERROR, topics.EVENT_REJECTED: DiagnosticStatus.ERROR,
          topics.EVENT_DECK_FAILED: DiagnosticStatus.ERROR,
          topics.EVENT_IGNORED: DiagnosticStatus.WARN}


class BridgeNode(Node):
    """DDS in and out of a :class:`DeckMaster`."""

    def __init__(self, stop: StopRequest | None = None):
        # Lean: no parameter services, rosout or type-description service.  rclpy's
        # executor rebuilds its wait set over every entity on each spin, and those
        # services tripled the cost of a coupling step (bench/RESULTS.md).
        super().__init__(topics.BRIDGE_NODE_NAME, **qos.LEAN_NODE)
        p = declare(self, BRIDGE_PARAMETERS)
        deck = DeckParameters.from_parameters(p)
        h_ns = topics.to_ns(p['coupling_step'])
        names = p['roster']
        joins = p['join_times'] or [0.0] * len(names)
        leaves = p['leave_times'] or [topics.STAYS] * len(names)
        if not (len(names) == len(joins) == len(leaves)):
            raise ParameterError('roster, join_times and leave_times must have equal lengths')
        try:
            span = Span.from_parameters(p)
            crossings = crossings_from(p, joins)
        except SpanError as exc:
            raise ParameterError(str(exc)) from None
        roster = roster_from(names, joins, leaves)
        self.master = DeckMaster(deck, h_ns, round(p['duration'] / (h_ns * 1e-9)), roster,
                                 p['initial_displacement'], p['initial_velocity'],
                                 motion_from(p), span, crossings,
                                 rules=rules_from(p, roster, h_ns * 1e-9))
        self.deck_area = p['length'] * p['width']
        self.expected_hosts = p['expected_hosts']
        self.foreign_walkers = list(p['foreign_walkers'] or [])
        unknown = sorted(set(self.foreign_walkers) - set(names or []))
        if unknown:
            raise ParameterError(f'foreign_walkers {", ".join(unknown[:5])} are not in the roster')
        self.expect_recorder = p['expect_recorder']
        self.loss_timeout = p['loss_timeout']
        self.discovery_timeout = p['discovery_timeout']
        self.progress_interval = p['progress_interval']

        # an endpoint whose QoS does not match says so at once (qos.incompatible_qos_callbacks)
        self.qos_mismatches: list[tuple[str, str]] = []      # (topic, policy kind)
        self.deck_pub = self.create_publisher(JointTrajectory, topics.DECK.name,
                                              qos.profile(topics.DECK),
                                              event_callbacks=self._qos_events(topics.DECK)[1])
        self.clock_pub = self.create_publisher(Clock, topics.CLOCK.name,
                                               qos.profile(topics.CLOCK))
        self.events_pub = self.create_publisher(DiagnosticArray, topics.EVENTS.name,
                                                qos.profile(topics.EVENTS),
                                                event_callbacks=self._qos_events(topics.EVENTS)[1])
        # the 3D scene: the deck and the trace of its displacement (bridge_node.scene)
        self.scene_pub = self.create_publisher(MarkerArray, topics.SCENE.name,
                                               qos.profile(topics.SCENE))
        self.scene = DeckScene(p['scene_rate'], h_ns, self.master.span)
        # the walkers' order parameter R = |mean exp(i phase)| of each step, with the scene
        self.order_pub = self.create_publisher(JointState, topics.ORDER.name,
                                               qos.profile(topics.ORDER))
        self._order_msg = JointState(name=['order_parameter'], position=[0.0])
        self._phases, self._phase_count_total = PhaseSum(), 0
        # (step time ns, phases) of the last complete step: R is taken when published
        self.order = (-1, PhaseSum())
        # taken serialised: the reader decodes a host's names only when they change
        self.batch_reader = ForceBatchReader()
        self.batch_sub = self.create_subscription(
            JointState, topics.FOOT_FORCES.name, self._on_batch,
            qos.profile(topics.FOOT_FORCES), raw=True,
            event_callbacks=self._qos_events(topics.FOOT_FORCES)[0])
        self.single_sub = self.create_subscription(
            WrenchStamped, topics.FOOT_FORCE.name, self._on_single,
            qos.profile(topics.FOOT_FORCE),
            event_callbacks=self._qos_events(topics.FOOT_FORCE)[0])

        self.stop = stop if stop is not None else StopRequest()
        self.step_wall_start = time.monotonic()
        self.stepping_wall_start = None
        self.discovery_seconds = 0.0
        self._next_progress = 0.0
        # messages built once, refilled every step
        self._clock_msg = Clock()
        self._deck_writer = DeckWriter() if self.master.span is None else DeckWriter(
            joints=[topics.mode_joint(i) for i in range(len(self.master.span.modes))])

    def _qos_events(self, topic):
        return qos.incompatible_qos_callbacks(
            'bridge_node', topic,
            on_mismatch=lambda policy: self.qos_mismatches.append((topic.name, policy)))

    @property
    def qos_endpoints(self) -> list:
        """The entities whose QoS events the main loop waits on."""
        return [self.deck_pub, self.events_pub, self.batch_sub, self.single_sub]

    @property
    def done(self) -> bool:
        return self.master.done

    @property
    def stop_requested(self) -> bool:
        return self.stop.requested

    # -- discovery ----------------------------------------------------------
    def discovery_complete(self) -> bool:
        """Every expected host, foreign walker and the recorder are matched.

        DDS's match counts, not the graph cache, decide; but foreign walkers
        read the deck and the events too, so their readers are counted in:
        counting hosts and recorder alone let a foreign walker's readers
        stand in for the recorder's, the run started before the recorder
        had matched, and a short run's deck went unrecorded.  Each foreign
        walker reads the deck (msgs_doc); those the graph shows reading the
        events are expected there.
        """
        readers = self.expected_hosts + (1 if self.expect_recorder else 0)
        foreign = len(self.foreign_walkers)
        return (self.deck_pub.get_subscription_count() >= readers + foreign
                and self.batch_sub.get_publisher_count() >= self.expected_hosts
                and self.single_sub.get_publisher_count() >= foreign
                and self.events_pub.get_subscription_count()
                >= readers + self._foreign_event_readers())

    def _foreign_event_readers(self) -> int:
        if not self.foreign_walkers:
            return 0
        names = set(self.foreign_walkers)
        return sum(1 for info in self.get_subscriptions_info_by_topic(topics.EVENTS.name)
                   if info.node_name in names)

    def waiting_line(self) -> str:
        """What the bridge is still waiting for, in one line."""
        parts = [f'deck subscribers {self.deck_pub.get_subscription_count()}',
                 f'foot-force publishers {self.batch_sub.get_publisher_count()}',
                 f'expected hosts {self.expected_hosts}', f'recorder {self.expect_recorder}']
        if self.foreign_walkers:
            matched = self.single_sub.get_publisher_count()
            names = ', '.join(self.foreign_walkers[:5]) + (' ...' if len(
                self.foreign_walkers) > 5 else '')
            parts.append(f'foreign walkers {matched} of {len(self.foreign_walkers)} '
                         f'({names}) on {topics.FOOT_FORCE.name}')
            bad = sorted({p for t, p in self.qos_mismatches if t == topics.FOOT_FORCE.name})
            if bad:
                parts.append(f'a publisher there offers an incompatible QoS ({", ".join(bad)}); '
                             f'msgs_doc requires {qos.describe(topics.FOOT_FORCE)}')
        return ', '.join(parts)

    def wait_for_discovery(self, executor) -> bool:
        start = time.monotonic()
        next_line = start + WAITING_LINE_S
        while not self.discovery_complete():
            now = time.monotonic()
            if self.stop_requested or now - start > self.discovery_timeout:
                return False
            if now > next_line:
                print(f'bridge_node: waiting {now - start:.0f} s: {self.waiting_line()}',
                      file=sys.stderr, flush=True)
                next_line = now + WAITING_LINE_S
            executor.spin_once(timeout_sec=0.05)
        self.discovery_seconds = time.monotonic() - start
        return True

    # -- stepping: bytes to and from the core ---------------------------------
    def start(self):
        self.stepping_wall_start = time.monotonic()
        self._publish_events([self.master.started_event()])
        self._send(*self.master.begin_step())

    def _send(self, deck: DeckSample, events: list[Event]):
        if events:
            self._publish_events(events)
        # The deck state first: the walkers wait for it; /clock is for
        # everybody else and goes out while they compute.
        self.deck_pub.publish(self._deck_writer.encode(
            deck.t_ns, deck.position, deck.velocity, deck.acceleration))
        self.step_wall_start = time.monotonic()
        frame = self.scene.step(deck.t_ns, self.master.y,
                                None if self.master.span is None else deck.position)
        if frame is not None:
            self.scene_pub.publish(frame)
            if self.order[0] >= 0 and self._phase_count_total:
                topics.ns_to_stamp(self.order[0], self._order_msg.header.stamp)
                self._order_msg.position = [self.order[1].order_parameter]
                self.order_pub.publish(self._order_msg)
        topics.ns_to_stamp(deck.t_ns, self._clock_msg.clock)
        self.clock_pub.publish(self._clock_msg)
        t = deck.t_ns * 1e-9
        if t >= self._next_progress:
            on = self.master.roster.active_count
            density = on / self.deck_area if self.deck_area > 0 else 0.0
            print(f'PROGRESS {t:.6f} {self.master.steps * self.master.h:.6f} {on} {density:.4f}',
                  flush=True)
            self._next_progress += self.progress_interval

    def _advance(self):
        """The step is complete: advance the deck and send the next state."""
        self.master.stop_requested = self.stop_requested
        if self._phases.count:
            self.order = (self.master.t_ns, self._phases)
            self._phase_count_total += self._phases.count
        self._phases = PhaseSum()
        self.master.complete_step()
        if self.master.failure is not None:
            self.get_logger().error(self.master.failure)
            self._publish_events([Event('/bridge', topics.EVENT_DECK_FAILED,
                                        {'message': self.master.failure})])
        if not self.master.done:
            self._send(*self.master.begin_step())

    def _on_batch(self, data: bytes):
        batch = self.batch_reader.read(data)
        if len(batch.phase) and batch.stamp_ns == self.master.t_ns:
            self._phases.add(batch.phase)
        slots = self.master.roster.slots(batch.names, cache_key=batch.frame_id)
        events = self.master.answer_batch(slots, batch.stamp_ns, batch.continuous,
                                          batch.impulsive, batch.frame_id)
        self._answered(events)

    def _on_single(self, msg: WrenchStamped):
        name, t_ns, continuous, impulsive = read_foot_force(msg)
        self._answered(self.master.answer_single(name, t_ns, continuous, impulsive))

    def _answered(self, events: list[Event]):
        """After answers: say what was rejected or ignored; advance once the step is complete."""
        if events:
            for e in events:
                if e.kind == topics.EVENT_REJECTED:
                    self.get_logger().error(
                        f'{e.who.rsplit("/", 1)[-1]} rejected ({e.values["reason"]}: received '
                        f'{e.values["continuous_n"]} N continuous, {e.values["impulsive_n"]} N '
                        'impulsive); it answers 0 N from now on')
                else:
                    self.get_logger().warn(f'answer under {e.who.rsplit("/", 1)[-1]} ignored '
                                           f'({e.values["reason"]})')
            self._publish_events(events)
        if self.master.complete and not self.done:
            self._advance()

    def check_progress(self):
        """Called from the main loop: empty steps, losses, a stop request."""
        if self.done:
            return
        if self.stop_requested:
            self.master.done = True
            return
        # Steps with nobody on the deck need no replies; let the spinner run now and then.
        for _ in range(256):
            if self.done or not self.master.complete:
                break
            self._advance()
        if not self.done and time.monotonic() - self.step_wall_start > self.loss_timeout:
            lost = self.master.declare_lost(self.loss_timeout)
            names = [e.who.rsplit('/', 1)[-1] for e in lost]
            self.get_logger().error(
                f'{len(names)} walker(s) did not answer step {self.master.step} within '
                f'{self.loss_timeout:g} s and are lost: {", ".join(names[:10])}'
                + (' ...' if len(names) > 10 else ''))
            self._publish_events(lost)
            if self.master.complete:
                self._advance()

    def _publish_events(self, events: list[Event]):
        msg = DiagnosticArray()
        t_ns = self.master.t_ns
        topics.ns_to_stamp(t_ns, msg.header.stamp)
        t = repr(t_ns * 1e-9)
        lost = bool(self.master.roster.lost_names or self.master.roster.rejected_names)
        for e in events:
            status = DiagnosticStatus()
            status.level = _LEVEL.get(e.kind, DiagnosticStatus.OK)
            if e.kind == topics.EVENT_FINISHED and lost:
                status.level = DiagnosticStatus.WARN
            status.name = e.who
            status.message = e.kind
            status.values = [KeyValue(key='time', value=t),
                             KeyValue(key='step', value=str(self.master.step))]
            status.values += [KeyValue(key=k, value=v) for k, v in e.values.items()]
            msg.status.append(status)
        self.events_pub.publish(msg)

    def finish(self) -> dict:
        self._publish_events([self.master.finished_event()])
        wall = time.monotonic() - (self.stepping_wall_start or time.monotonic())
        summary = self.master.summary()
        sim = summary['simulated_seconds']
        summary.update({
            'deck_area_m2': self.deck_area,
            'wall_seconds': wall,
            'steps_per_second': summary['steps'] / wall if wall > 0 else None,
            'real_time_factor': sim / wall if wall > 0 else None,
            'discovery_seconds': self.discovery_seconds,
        })
        return summary


def main(argv=None):
    """Entry script ``bridge_node``."""
    qos.use_fastdds_profile()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    try:
        node = BridgeNode(stop)
    except ParameterError as exc:
        print(f'bridge_node: error: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETER

    executor = SubscriptionSpinner(node.context, [node.batch_sub, node.single_sub],
                                   node.qos_endpoints)
    rc = EXIT_OK
    if not node.wait_for_discovery(executor):
        if node.stop_requested:
            print('bridge_node: stopped before the run started', file=sys.stderr)
        else:
            print(f'bridge_node: error: discovery incomplete after {node.discovery_timeout:g} s '
                  f'({node.waiting_line()})', file=sys.stderr)
        rc = EXIT_DISCOVERY
    else:
        node.start()
        while not node.done:
            executor.spin_once(timeout_sec=0.0 if node.master.complete else 0.1)
            node.check_progress()
        if node.master.failure is not None:
            print(f'bridge_node: error: {node.master.failure}', file=sys.stderr)
            rc = EXIT_DISCOVERY
    summary = node.finish()
    print('SUMMARY ' + json.dumps(summary), flush=True)
    executor = None          # its wait set holds the subscriptions about to be destroyed
    if rc == EXIT_OK or node.master.failure is not None:   # the recorder drains what was sent
        leave_after_readers(node, [node.batch_sub, node.single_sub],
                            [node.deck_pub, node.events_pub, node.scene_pub, node.order_pub])
    node.destroy_node()
    rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
