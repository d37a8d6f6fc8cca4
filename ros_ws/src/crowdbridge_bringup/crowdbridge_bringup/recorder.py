"""``crowd_recorder``: record the co-simulation topics to rosbag2 MCAP.

Raw (serialised) subscriptions hand over the CDR bytes as they came off the
wire; the ``rosbags`` library writes them in the layout rosbag2's MCAP
storage writes: profile ``ros2``, ``ros2msg`` schemas with the full Jazzy
message definitions, ``cdr`` encoding, ``offered_qos_profiles`` and
``topic_type_hash`` (RIHS01) in the channel metadata, a ``rosbag2`` metadata
record, zstd-compressed chunks, and ``metadata.yaml`` beside the file::

    <dir>/<dir>_0.mcap
    <dir>/metadata.yaml

Long runs split like ``ros2 bag record --max-bag-size/--max-bag-duration``:
a new file ``<dir>_1.mcap``, ``<dir>_2.mcap`` ... once the current one holds
``max_bag_size`` bytes or ``max_bag_duration`` simulated seconds; each file
is a complete MCAP (every schema and channel), all of them listed in
``metadata.yaml`` (``relative_file_paths``, ``files``).

Log times are the messages' own ``header.stamp`` (simulation time), so a
recording does not depend on wall-clock scheduling.  Chunks are flushed to
disk as they fill; on SIGINT or SIGTERM, or when the bridge announces the
end of the run, the recorder drains what is still queued and finalises the
file, so a run stopped half-way is still a valid recording.

The recorder is not in the lockstep: it takes what has queued in bursts,
every ``take_interval`` (wall-clock) seconds, rather than waking for every
message (``take_interval`` 0: as before).  On 2 cores a recorder woken by
each deck state and each reply competed with the bridge and the host for a
core just when they had work on the step's critical path: 1000 walkers ran
at 4.78x real time recorded that way and 5.11x with 5 ms bursts (medians of
6 rotated rounds, 6.07x unrecorded; ``bench/recorder_bursts.py``).  The
readers keep 5000 messages a topic, so a burst of 5 ms never loses one.
"""

from __future__ import annotations

import json
import struct
import sys
import tempfile
import time
from io import BytesIO
from pathlib import Path

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.rosbag2.storage_mcap import Channel as McapChannel
from rosbags.rosbag2.storage_mcap import (
    McapWriter,
    write_channel,
    write_schema,
    write_string,
)
from rosbags.typesys import Stores, get_typestore

from crowdbridge_protocol import qos, topics
from crowdbridge_protocol.spinning import StopRequest, SubscriptionSpinner, leave_within

# rosbag2 writes "infinite" QoS durations this way.
_INFINITE = QosTime(sec=2147483647, nsec=4294967295)


def rosbags_qos(profile) -> Qos:
    """Rclpy QoSProfile -> the rosbags record of it, for offered_qos_profiles."""
    return Qos(
        history=QosHistory[profile.history.name],
        depth=profile.depth,
        reliability=QosReliability[profile.reliability.name],
        durability=QosDurability[profile.durability.name],
        deadline=_INFINITE, lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False)


def header_stamp_ns(cdr: bytes, offset: int = 4) -> int:
    """``header.stamp`` of a serialised message that starts with std_msgs/Header.

    ``offset`` 8 for a MarkerArray: its first marker's header, after the count.
    """
    little = cdr[1] & 1
    sec, nanosec = struct.unpack_from('<iI' if little else '>iI', cdr, offset)
    return sec * 1_000_000_000 + nanosec


def bag_file(directory: Path, index: int = 0) -> Path:
    """The MCAP file ``index`` of a run directory, as rosbag2 names it (split: 1, 2, ...)."""
    return directory / f'{directory.name}_{index}.mcap'


def bag_files(directory: Path) -> list[Path]:
    """Every MCAP file of a recording, in order: those its metadata.yaml lists."""
    meta = directory / 'metadata.yaml'
    if not meta.exists():
        return [bag_file(directory)]
    info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
    return [directory / name for name in info['relative_file_paths']]


#: chunk compression of a recording: zstd (the default) or none (faster to write, ~3-5x larger)
COMPRESSIONS = ('zstd', 'none')


class RecorderError(RuntimeError):
    """The output cannot be written."""


def check_output(directory: Path) -> None:
    """Refuse an existing or unwritable output directory, before anything starts."""
    if directory.exists():
        raise RecorderError(f'{directory} exists already; not overwriting a recording')
    probe = directory.absolute().parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise RecorderError(f'cannot write the recording {directory}: {probe} is not a directory')
    try:  # the only test that also holds for root and read-only file systems
        tempfile.TemporaryDirectory(dir=probe).cleanup()
    except OSError as exc:
        raise RecorderError(f'cannot write the recording {directory}: {probe}: '
                            f'{exc.strerror}') from None


class Rosbag2McapStorage(McapWriter):
    """rosbags' MCAP storage, as rosbag2 (Jazzy) lays it out.

    Two differences from rosbags 0.11.9 (pinned): the file is
    ``<dir>/<dir>_<index>.mcap``, and each channel's metadata carries
    ``topic_type_hash`` (RIHS01) beside ``offered_qos_profiles``.
    """

    def __init__(self, path: Path, compression: CompressionMode, index: int = 0) -> None:
        super().__init__(path, compression)
        target = bag_file(path, index)
        self.path.rename(target)          # the file is open: the handle stays valid
        self.path = target

    def continue_from(self, previous: Rosbag2McapStorage) -> None:
        """Start this (split) file with every schema and channel of ``previous``."""
        for schema in previous.schemas:
            self.schemas.append(schema)
            write_schema(self.chunk.bio, schema)
        for channel in previous.channels:
            self.channels.append(channel)
            self.channel_stats[channel.id] = 0
            write_channel(self.chunk.bio, channel, self.schemas)

    @property
    def size(self) -> int:
        """Bytes written so far, the open chunk counted uncompressed."""
        return self.bio.tell() + self.chunk.bio.tell()

    def add_connection(self, connection, offered_qos_profiles: str) -> None:
        metadata = BytesIO()
        for key, value in (('offered_qos_profiles', offered_qos_profiles),
                           ('topic_type_hash', connection.digest)):
            write_string(metadata, key)
            write_string(metadata, value)
        self.channels.append(McapChannel(
            connection.id, connection.msgtype, connection.topic,
            connection.ext.serialization_format, metadata.getvalue()))
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)


class Rosbag2Writer(Writer):
    """rosbags' rosbag2 writer with :class:`Rosbag2McapStorage`, split by size or duration.

    ``max_bag_size`` (bytes) and ``max_bag_duration`` (ns of log time), 0
    for no limit: the limit reached, the file is finished and the next
    message opens ``<dir>_<k+1>.mcap``, as rosbag2's writer splits.
    """

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: Rosbag2McapStorage}

    def __init__(self, path: Path, *args, max_bag_size: int = 0, max_bag_duration: int = 0,
                 **kwargs) -> None:
        super().__init__(path, *args, **kwargs)
        self.max_bag_size = max_bag_size
        self.max_bag_duration = max_bag_duration
        self.files: list[dict] = []       # the finished files: path, start, end, count
        self._file = {'start': None, 'end': 0, 'count': 0}

    def write(self, connection, timestamp: int, data) -> None:
        f = self._file
        if f['count'] and ((self.max_bag_size and self.storage.size >= self.max_bag_size)
                           or (self.max_bag_duration
                               and timestamp - f['start'] >= self.max_bag_duration)):
            self._split()
            f = self._file
        super().write(connection, timestamp, data)
        f['start'] = timestamp if f['start'] is None else min(f['start'], timestamp)
        f['end'] = max(f['end'], timestamp)
        f['count'] += 1

    def _split(self) -> None:
        old = self.storage
        done = {**self._file, 'path': old.path.name}
        # the file's own rosbag2 metadata record: itself alone
        old.close(self.version, yaml.safe_dump({
            'version': self.version, 'storage_identifier': 'mcap',
            'relative_file_paths': [done['path']],
            'starting_time': {'nanoseconds_since_epoch': done['start']},
            'duration': {'nanoseconds': done['end'] - done['start']},
            'message_count': done['count']}, sort_keys=False).strip())
        self.files.append(done)
        self.storage = Rosbag2McapStorage(self.path, self.compression_mode, len(self.files))
        self.storage.continue_from(old)
        self._file = {'start': None, 'end': 0, 'count': 0}

    def close(self) -> None:
        last = self.storage.path.name
        super().close()
        if not self.files:
            return
        # rosbags wrote the metadata of the last file alone: list every file
        files = self.files + [{**self._file, 'path': last}]
        doc = yaml.safe_load(self.metapath.read_text())
        info = doc['rosbag2_bagfile_information']
        info['relative_file_paths'] = [f['path'] for f in files]
        info['files'] = [{'path': f['path'],
                          'starting_time': {'nanoseconds_since_epoch': f['start'] or 0},
                          'duration': {'nanoseconds': max(0, f['end'] - (f['start'] or 0))},
                          'message_count': f['count']} for f in files]
        tmp = self.metapath.with_suffix('.yaml.tmp')
        tmp.write_text(yaml.safe_dump(doc, sort_keys=False))
        tmp.replace(self.metapath)


class BagWriter:
    """A rosbag2 MCAP writer for the co-simulation topics (rosbags underneath)."""

    def __init__(self, directory: Path, recorded=None, compression: str = 'zstd',
                 max_bag_size: int = 0, max_bag_duration: float = 0.0):
        check_output(directory)
        if compression not in COMPRESSIONS:
            raise RecorderError(f'compression must be one of {", ".join(COMPRESSIONS)}, got '
                                f'{compression!r}')
        if max_bag_size < 0 or not max_bag_duration >= 0:
            raise RecorderError(f'max_bag_size (bytes) and max_bag_duration (s) must be >= 0 '
                                f'(0: no split), got {max_bag_size!r} and {max_bag_duration!r}')
        self.directory = directory
        self.writer = Rosbag2Writer(directory, version=Writer.VERSION_LATEST,
                                    storage_plugin=StoragePlugin.MCAP,
                                    max_bag_size=int(max_bag_size),
                                    max_bag_duration=round(max_bag_duration * 1e9))
        if compression == 'zstd':          # chunks compressed in the file (rosbag2's storage mode)
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        typestore = get_typestore(Stores.ROS2_JAZZY)
        self.connections = {}
        for topic in recorded or [t for t in topics.TOPICS if t.recorded]:
            self.connections[topic.name] = self.writer.add_connection(
                topic.name, topic.type, typestore=typestore,
                offered_qos_profiles=[rosbags_qos(qos.profile(topic))])
        self.count = 0

    def write(self, topic: str, cdr: bytes, log_time_ns: int | None = None) -> None:
        if log_time_ns is not None:
            stamp = log_time_ns
        elif topic == topics.SCENE.name:      # a MarkerArray: its first marker's stamp
            stamp = header_stamp_ns(cdr, 8) if len(cdr) >= 16 else 0
        else:
            stamp = header_stamp_ns(cdr)
        self.writer.write(self.connections[topic], stamp, cdr)
        self.count += 1

    def close(self) -> None:
        self.writer.close()


class CrowdRecorder(Node):
    """Subscribes raw to every recorded topic and writes each message as it comes."""

    def __init__(self):
        super().__init__(topics.RECORDER_NODE_NAME, **qos.LEAN_NODE)
        output = self.declare_parameter('output', '').value
        self.drain_seconds = float(self.declare_parameter('drain_seconds', 0.5).value)
        # wall-clock seconds between bursts of taking what queued (0: wake for every message)
        self.take_interval = float(self.declare_parameter(
            'take_interval', topics.RECORDER_TAKE_INTERVAL).value)
        if not output:
            raise RecorderError('set the output directory: -p output:=DIR')
        if not 0.0 <= self.take_interval <= 1.0:
            raise RecorderError(f'take_interval must be 0-1 s, got {self.take_interval!r}')
        hosts = int(self.declare_parameter('expected_hosts', 0).value)
        # decimation: the foot forces of every k-th coupling step only (the rest is exact)
        self.record_every = int(self.declare_parameter('record_every', 1).value)
        self.h_ns = round(float(self.declare_parameter('coupling_step', 0.01).value) * 1e9)
        if self.record_every < 1:
            raise RecorderError(f'record_every must be >= 1, got {self.record_every}')
        foreign = int(self.declare_parameter('expected_foreign_walkers', 0).value)
        compression = str(self.declare_parameter('compression', 'zstd').value)
        # split files (rosbag2's --max-bag-size, --max-bag-duration; 0: one file)
        max_size = int(self.declare_parameter('max_bag_size', 0).value)
        max_duration = float(self.declare_parameter('max_bag_duration', 0.0).value)
        self.bag = bag = BagWriter(Path(output), compression=compression,
                                   max_bag_size=max_size, max_bag_duration=max_duration)
        self.finished = False
        self.falls: dict[str, int] = {}     # fell events recorded, by reason
        # The writers each reader must have matched (our side) before the run
        # starts: the bridge's deck and events, every host's foot forces,
        # strides and events, every foreign walker's foot force.
        self.expected_writers = {topics.DECK.name: 1, topics.FOOT_FORCES.name: hosts,
                                 topics.FOOT_FORCE.name: foreign,
                                 topics.STRIDES.name: hosts, topics.EVENTS.name: 1 + hosts,
                                 topics.SCENE.name: 1 + hosts, topics.ORDER.name: 1}
        self.subs = []
        for topic in topics.TOPICS:
            if topic.name in bag.connections and topic.name != topics.EVENTS.name:
                self._subscribe(topic)

    def _subscribe(self, topic):
        self.subs.append(self.create_subscription(
            topics.message_class(topic.type), topic.name, self._writer_for(topic),
            qos.recording_profile(topic), raw=True,
            event_callbacks=qos.incompatible_qos_callbacks('crowd_recorder', topic)[0]))

    def connected(self) -> bool:
        """Our side of the match with every writer we expect."""
        return all(sub.get_publisher_count() >= self.expected_writers.get(sub.topic_name, 0)
                   for sub in self.subs)

    def announce_ready(self) -> None:
        """Subscribe to /crowd/events last: the bridge waits for that reader to start.

        DDS matches each side on its own; the bridge's count of our readers
        says nothing of ours of its writers.  Subscribing to the events only
        once our other readers have matched their writers makes the bridge's
        count of events readers mean "the recorder is ready".
        """
        if topics.EVENTS.name in self.bag.connections:
            self._subscribe(topics.EVENTS)

    def _writer_for(self, topic):
        decimated = self.record_every > 1 and topic.name in (topics.FOOT_FORCES.name,
                                                               topics.FOOT_FORCE.name)

        def on_message(cdr: bytes):
            if decimated and (header_stamp_ns(cdr) // self.h_ns) % self.record_every:
                return
            self.bag.write(topic.name, cdr)
            if topic.name == topics.EVENTS.name:
                msg = deserialize_message(cdr, DiagnosticArray)
                if topics.run_finished(msg):
                    self.finished = True
                for status in msg.status:
                    if status.message == topics.EVENT_FELL:
                        why = {kv.key: kv.value for kv in status.values}.get('reason', '?')
                        self.falls[why] = self.falls.get(why, 0) + 1
        return on_message


#: how long the recorder's DDS teardown may take once its bag is closed, s (the launcher
#: waits 30 s before it interrupts the recorder)
TEARDOWN_S = 10.0

#: what the recorder counted of the run's events, beside the recording
FALLS_FILE = 'falls.json'


def write_falls(directory: Path, falls: dict[str, int]) -> None:
    """The walkers that fell, by reason: the run line and the run's summary count them."""
    (directory / FALLS_FILE).write_text(json.dumps(
        {'walkers_fallen': sum(falls.values()), 'fall_reasons': dict(sorted(falls.items()))},
        indent=2) + '\n')


def take_falls(directory: Path) -> dict:
    """What :func:`write_falls` wrote, removing the file ({} if the recorder wrote nothing).

    The launcher moves it into ``run_summary.json``: the run directory keeps
    rosbag2's layout and the run's two files.
    """
    path = directory / FALLS_FILE
    try:
        falls = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    path.unlink(missing_ok=True)
    return falls


def main(argv=None):
    """Entry script ``crowd_recorder``: ``crowd_recorder --ros-args -p output:=DIR``."""
    qos.use_fastdds_profile()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    try:
        node = CrowdRecorder()
    except (RecorderError, OSError) as exc:
        print(f'crowd_recorder: error: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    bag, drain = node.bag, node.drain_seconds
    try:
        while not (stop.requested or node.connected()):
            time.sleep(0.01)
        node.announce_ready()
        executor = SubscriptionSpinner(node.context, node.subs, node.subs)
        while not (stop.requested or node.finished):
            if executor.spin_once(timeout_sec=0.1) and node.take_interval:
                while executor.spin_once(timeout_sec=0.0):    # the burst: all that queued
                    pass
                time.sleep(node.take_interval)
        # Drain what is still queued: stop after `drain` seconds of waits that found no
        # message.  Quiet time is counted from empty waits only: a process descheduled
        # under load must still take what queued up meanwhile (counting wall-clock time
        # since the last message lost the last ~0.8 s of a run once).
        deadline = time.monotonic() + 30.0
        quiet_since = None
        while time.monotonic() < deadline:
            if executor.spin_once(timeout_sec=0.05):
                quiet_since = None
                continue
            quiet_since = quiet_since or time.monotonic()
            if time.monotonic() - quiet_since >= drain:
                break
    finally:
        bag.close()
        write_falls(bag.directory, node.falls)
        files = [f['path'] for f in bag.writer.files] + [bag_file(
            bag.directory, len(bag.writer.files)).name]
        print(f'crowd_recorder: wrote {bag.count} messages to {bag.directory}/'
              f'{files[0] if len(files) == 1 else "{" + ",".join(files) + "}"}',
              file=sys.stderr, flush=True)
        leave_within(TEARDOWN_S, 'crowd_recorder')     # the recording is complete
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
