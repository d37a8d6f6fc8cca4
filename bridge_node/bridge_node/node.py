"""The ``/bridge`` node: deck dynamics and master of the lockstep co-simulation.

Protocol (see ``msgs_doc/`` and the architecture page), coupling step k:

1. publish the deck state at ``t_k`` on ``/bridge/deck``, then ``/clock``;
2. wait until every active walker has answered with its mean foot force over
   ``[t_k, t_k + h)`` (batched per host on ``/crowd/foot_forces``, or per
   walker on ``/crowd/foot_force``);
3. advance the deck exactly under the summed force, go to step k + 1.

A walker that has not answered within ``loss_timeout`` wall-clock seconds is
declared lost: logged, published on ``/crowd/events``, left out from then
on, and listed in the summary.

Standard output carries two kinds of machine-readable lines for the
``crowdbridge run`` launcher: ``PROGRESS <t> <duration>`` and, at the end,
``SUMMARY <json>``.
"""

from __future__ import annotations

import json
import math
import signal
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from . import protocol
from .cdr import BatchReader, DeckWriter
from .deck import DeckIntegrator, DeckParameters
from .lockstep import Roster
from .spinning import SubscriptionSpinner

NEVER = -1.0  # leave_times entry for a walker that stays to the end


class ParameterError(ValueError):
    """A parameter of the bridge is out of range."""


class BridgeNode(Node):
    """Deck dynamics plus the lockstep barrier."""

    def __init__(self):
        # Lean: no parameter services, rosout or type-description service.  rclpy's
        # executor rebuilds its wait set over every entity on each spin, and those
        # services tripled the cost of a coupling step (bench/RESULTS.md).
        super().__init__(protocol.BRIDGE_NODE_NAME, **protocol.LEAN_NODE)
        d = self.declare_parameter
        d('mass', DeckParameters.mass)
        d('damping', DeckParameters.damping)
        d('stiffness', DeckParameters.stiffness)
        d('damping_scale', 1.0)
        d('stiffness_scale', 1.0)
        d('initial_displacement', 0.0)
        d('initial_velocity', 0.0)
        d('coupling_step', 0.01)
        d('duration', 10.0)
        d('roster', Parameter.Type.STRING_ARRAY)
        d('join_times', Parameter.Type.DOUBLE_ARRAY)
        d('leave_times', Parameter.Type.DOUBLE_ARRAY)
        d('expected_hosts', 0)
        d('expect_recorder', False)
        d('loss_timeout', 10.0)
        d('discovery_timeout', 120.0)
        d('progress_interval', 1.0)
        self._read_parameters()

        self.deck_pub = self.create_publisher(JointTrajectory, protocol.DECK.name,
                                              protocol.DECK.qos_profile)
        self.clock_pub = self.create_publisher(Clock, protocol.CLOCK.name,
                                               protocol.CLOCK.qos_profile)
        self.events_pub = self.create_publisher(DiagnosticArray, protocol.EVENTS.name,
                                                protocol.EVENTS.qos_profile)
        # taken serialised: the reader decodes a host's names only when they change
        self.batch_reader = BatchReader()
        self.batch_sub = self.create_subscription(
            JointState, protocol.FOOT_FORCES.name, self._on_batch,
            protocol.FOOT_FORCES.qos_profile, raw=True)
        self.single_sub = self.create_subscription(
            WrenchStamped, protocol.FOOT_FORCE.name, self._on_single,
            protocol.FOOT_FORCE.qos_profile)

        self.step = 0
        self.y = self.initial_displacement
        self.v = self.initial_velocity
        self.a = self.integrator.acceleration(self.y, self.v, 0.0)
        self.done = False
        self.stop_requested = False
        self.step_wall_start = time.monotonic()
        self.stepping_wall_start = None
        self.discovery_seconds = 0.0
        self.peak = abs(self.y)
        self._next_progress = 0.0
        self._ignored_replies = 0
        # messages built once, refilled every step
        self._clock_msg = Clock()
        self._deck_writer = DeckWriter('world', protocol.DECK_JOINT)

    # -- parameters ---------------------------------------------------------
    def _value(self, name):
        try:
            return self.get_parameter(name).value
        except ParameterUninitializedException:
            return None

    def _read_parameters(self):
        p = {name: self._value(name) for name in (
            'mass', 'damping', 'stiffness', 'damping_scale', 'stiffness_scale',
            'initial_displacement', 'initial_velocity', 'coupling_step', 'duration',
            'roster', 'join_times', 'leave_times', 'expected_hosts', 'expect_recorder',
            'loss_timeout', 'discovery_timeout', 'progress_interval')}
        for name in ('damping_scale', 'stiffness_scale'):
            if not (math.isfinite(p[name]) and p[name] >= 0.0):
                raise ParameterError(f'{name} must be >= 0, got {p[name]!r}')
        try:
            deck = DeckParameters.scaled(p['mass'], p['damping'], p['stiffness'],
                                         p['damping_scale'], p['stiffness_scale'])
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
        h = p['coupling_step']
        h_ns = round(h * 1e9) if math.isfinite(h) else 0
        if h_ns <= 0:
            raise ParameterError(f'coupling_step must be > 0 s, got {h!r}')
        if not (math.isfinite(p['duration']) and p['duration'] > 0.0):
            raise ParameterError(f'duration must be > 0 s, got {p["duration"]!r}')
        for name in ('loss_timeout', 'discovery_timeout', 'progress_interval'):
            if not (p[name] > 0.0):
                raise ParameterError(f'{name} must be > 0 s, got {p[name]!r}')
        names = list(p['roster'] or [])
        joins = list(p['join_times'] or [0.0] * len(names))
        leaves = list(p['leave_times'] or [NEVER] * len(names))
        if not (len(names) == len(joins) == len(leaves)):
            raise ParameterError('roster, join_times and leave_times must have equal lengths')
        end_ns = 2 ** 62
        self.roster = Roster(
            names, [round(t * 1e9) for t in joins],
            [end_ns if t == NEVER else round(t * 1e9) for t in leaves])
        self.deck_params = deck
        self.h_ns = h_ns
        self.h = h_ns * 1e-9
        self.integrator = DeckIntegrator(deck, self.h)
        self.n_steps = max(1, round(p['duration'] / self.h))
        self.initial_displacement = float(p['initial_displacement'])
        self.initial_velocity = float(p['initial_velocity'])
        self.expected_hosts = int(p['expected_hosts'])
        self.expect_recorder = bool(p['expect_recorder'])
        self.loss_timeout = float(p['loss_timeout'])
        self.discovery_timeout = float(p['discovery_timeout'])
        self.progress_interval = float(p['progress_interval'])

    # -- discovery ----------------------------------------------------------
    def discovery_complete(self) -> bool:
        """Every expected host and the recorder are matched (DDS, not the graph cache).

        Hosts subscribe to the events too, so the recorder's events reader is
        only known matched when the count reaches hosts + recorder (counting
        the recorder alone lost the first join event now and then).
        """
        readers = self.expected_hosts + (1 if self.expect_recorder else 0)
        return (self.deck_pub.get_subscription_count() >= readers
                and self.batch_sub.get_publisher_count() >= self.expected_hosts
                and self.events_pub.get_subscription_count() >= readers)

    def wait_for_discovery(self, executor) -> bool:
        start = time.monotonic()
        while not self.discovery_complete():
            if self.stop_requested or time.monotonic() - start > self.discovery_timeout:
                return False
            executor.spin_once(timeout_sec=0.05)
        self.discovery_seconds = time.monotonic() - start
        return True

    # -- stepping -----------------------------------------------------------
    @property
    def t_ns(self) -> int:
        return self.step * self.h_ns

    def start(self):
        self.stepping_wall_start = time.monotonic()
        self._publish_events([('/bridge', protocol.EVENT_STARTED, DiagnosticStatus.OK, {
            'walkers': str(len(self.roster)), 'coupling_step_s': repr(self.h),
            'duration_s': repr(self.n_steps * self.h),
            'deck_natural_frequency_rad_s': repr(self.deck_params.natural_frequency),
        })])
        self._begin_step()

    def _begin_step(self):
        t_ns = self.t_ns
        outcome = self.roster.begin_step(self.step, t_ns)
        events = [(f'/crowd/{n}', protocol.EVENT_JOINED, DiagnosticStatus.OK, {})
                  for n in outcome.joined]
        events += [(f'/crowd/{n}', protocol.EVENT_LEFT, DiagnosticStatus.OK, {})
                   for n in outcome.left]
        if events:
            self._publish_events(events)

        # The deck state first: the walkers wait for it; /clock is for
        # everybody else and goes out while they compute.
        self.deck_pub.publish(self._deck_writer.encode(t_ns, self.y, self.v, self.a))
        self.step_wall_start = time.monotonic()
        protocol.ns_to_stamp(t_ns, self._clock_msg.clock)
        self.clock_pub.publish(self._clock_msg)

        t = t_ns * 1e-9
        if t >= self._next_progress:
            print(f'PROGRESS {t:.6f} {self.n_steps * self.h:.6f}', flush=True)
            self._next_progress += self.progress_interval

    def _complete_step(self):
        cont, total = self.roster.forces()
        self.y, self.v = self.integrator.advance(self.y, self.v, total)
        # The acceleration published for t_{k+1} uses the continuous force
        # only: an impulse is a spike in the interval, not a force at t_{k+1}.
        self.a = self.integrator.acceleration(self.y, self.v, cont)
        self.peak = max(self.peak, abs(self.y))
        self.step += 1
        if self.step >= self.n_steps or self.stop_requested:
            self.done = True
            return
        self._begin_step()

    def _on_batch(self, data: bytes):
        batch = self.batch_reader.read(data)
        slots = self.roster.slots(batch.name, cache_key=batch.frame_id)
        self.roster.answer(slots, batch.stamp_ns, batch.effort, batch.velocity)
        if self.roster.complete and not self.done:
            self._complete_step()

    def _on_single(self, msg: WrenchStamped):
        t_ns = protocol.stamp_to_ns(msg.header.stamp)
        name = msg.header.frame_id.rsplit('/', 1)[-1]
        slots = self.roster.slots([name])
        self.roster.answer(slots, t_ns, [msg.wrench.force.y], [msg.wrench.torque.y])
        if self.roster.complete and not self.done:
            self._complete_step()

    def check_progress(self):
        """Called from the main loop: empty steps, losses, a stop request."""
        if self.done:
            return
        if self.stop_requested:
            self.done = True
            return
        # Steps with nobody on the deck need no replies.
        while self.roster.complete and not self.done:
            self._complete_step()
            if self.step % 256 == 0:
                return
        if not self.done and time.monotonic() - self.step_wall_start > self.loss_timeout:
            missing = self.roster.missing()
            self.get_logger().error(
                f'{len(missing)} walker(s) did not answer step {self.step} within '
                f'{self.loss_timeout:g} s and are lost: {", ".join(missing[:10])}'
                + (' ...' if len(missing) > 10 else ''))
            self.roster.declare_lost(missing)
            self._publish_events([(f'/crowd/{n}', protocol.EVENT_LOST, DiagnosticStatus.ERROR,
                                   {'timeout_s': repr(self.loss_timeout)}) for n in missing])
            if self.roster.complete:
                self._complete_step()

    def _publish_events(self, events):
        msg = DiagnosticArray()
        protocol.ns_to_stamp(self.t_ns, msg.header.stamp)
        t = repr(self.t_ns * 1e-9)
        for name, kind, level, values in events:
            status = DiagnosticStatus()
            status.level = level
            status.name = name
            status.message = kind
            status.values = [KeyValue(key='time', value=t),
                             KeyValue(key='step', value=str(self.step))]
            status.values += [KeyValue(key=k, value=v) for k, v in values.items()]
            msg.status.append(status)
        self.events_pub.publish(msg)

    def finish(self) -> dict:
        wall = time.monotonic() - (self.stepping_wall_start or time.monotonic())
        sim = self.step * self.h
        lost = self.roster.lost_names
        self._publish_events([('/bridge', protocol.EVENT_FINISHED,
                               DiagnosticStatus.WARN if lost else DiagnosticStatus.OK, {
                                   'steps': str(self.step), 'walkers_lost': str(len(lost)),
                                   'stopped_early': str(self.step < self.n_steps)})])
        return {
            'steps': self.step,
            'steps_planned': self.n_steps,
            'simulated_seconds': sim,
            'stopped_early': self.step < self.n_steps,
            'wall_seconds': wall,
            'steps_per_second': self.step / wall if wall > 0 else None,
            'real_time_factor': sim / wall if wall > 0 else None,
            'discovery_seconds': self.discovery_seconds,
            'walkers': len(self.roster),
            'walkers_lost': lost,
            'deck_peak_m': self.peak,
            'final_deck': {'position_m': self.y, 'velocity_m_s': self.v},
            'deck_natural_frequency_hz': self.deck_params.natural_frequency / (2 * math.pi),
        }


def main(argv=None):
    """Entry script ``bridge_node``."""
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = BridgeNode()
    except ParameterError as exc:
        print(f'bridge_node: error: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2

    def request_stop(signum, frame):
        node.stop_requested = True

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)

    executor = SubscriptionSpinner(node.context, [node.batch_sub, node.single_sub])
    rc = 0
    if not node.wait_for_discovery(executor):
        if node.stop_requested:
            print('bridge_node: stopped before the run started', file=sys.stderr)
        else:
            print(f'bridge_node: error: discovery incomplete after {node.discovery_timeout:g} s '
                  f'(deck subscribers {node.deck_pub.get_subscription_count()}, '
                  f'foot-force publishers {node.batch_sub.get_publisher_count()}, '
                  f'expected hosts {node.expected_hosts}, recorder {node.expect_recorder})',
                  file=sys.stderr)
        rc = 3
    else:
        node.start()
        while not node.done:
            executor.spin_once(timeout_sec=0.0 if node.roster.complete else 0.1)
            node.check_progress()
    summary = node.finish()
    # Give reliable writers a moment to deliver the last samples.
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    print('SUMMARY ' + json.dumps(summary), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
