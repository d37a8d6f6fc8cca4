"""The per-step messages written and read as CDR bytes, against rclpy's own codec."""

import os

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from crowdbridge_protocol.codec import (
    BATCH_FIELDS,
    DeckWriter,
    ForceBatchReader,
    ForceBatchWriter,
    foot_force,
    read_deck,
    read_foot_force,
)

# name lists and frame ids of every length mod 4 and 8, so every padding case occurs
NAME_LISTS = ([], ['a'], ['ab', 'c'], ['ped_0001', 'xxxxxxx', 'é'],
              [f'ped_{i:04d}' for i in range(300)])
FRAME_IDS = ('', 'h', 'host_000', 'host_0001')


def arrays(n, seed):
    return np.random.default_rng(seed).normal(size=(3, n))


def named(values):
    """Three arrays as the writer's named arguments: phase, impulsive, continuous."""
    phase, impulsive, continuous = values
    return {'phase': phase, 'impulsive': impulsive, 'continuous': continuous}


@pytest.mark.parametrize('frame_id', FRAME_IDS)
@pytest.mark.parametrize('names', NAME_LISTS, ids=len)
def test_written_bytes_are_the_joint_state_rclpy_reads(names, frame_id):
    writer = ForceBatchWriter(frame_id)
    writer.set_names(names)
    position, velocity, effort = arrays(len(names), 1)
    msg = deserialize_message(writer.encode(12_345_678_901, phase=position, impulsive=velocity,
                                             continuous=effort),
                              JointState)
    assert msg.header.frame_id == frame_id and list(msg.name) == names
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_678_901)
    assert np.array_equal(msg.position, position)
    assert np.array_equal(msg.velocity, velocity)
    assert np.array_equal(msg.effort, effort)
    if names:       # rclpy pads empty arrays with spare bytes at the end; otherwise same size
        size = len(writer.encode(0, **named((position, velocity, effort))))
        assert size == len(serialize_message(msg))


@pytest.mark.parametrize('frame_id', FRAME_IDS)
@pytest.mark.parametrize('names', NAME_LISTS, ids=len)
def test_the_reader_decodes_what_rclpy_writes(names, frame_id):
    msg = JointState(name=names)
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 7
    msg.position, msg.velocity, msg.effort = (list(a) for a in arrays(len(names), 2))
    reader = ForceBatchReader()
    for _ in range(2):                    # decoding the names, then from the cache
        batch = reader.read(serialize_message(msg))
        assert batch.stamp_ns == 3_000_000_007 and batch.frame_id == frame_id
        assert batch.names == tuple(names)
        assert np.array_equal(batch.phase, msg.position)
        assert np.array_equal(batch.impulsive, msg.velocity)
        assert np.array_equal(batch.continuous, msg.effort)


def test_the_bytes_depend_only_on_the_content():
    writer = ForceBatchWriter('host_000')
    writer.set_names(['ped_0000', 'ped_0001'])
    a = writer.encode(10, **named(arrays(2, 3)))
    writer.encode(20, **named(arrays(2, 4)))
    assert writer.encode(10, **named(arrays(2, 3))) == a
    other = ForceBatchWriter('host_000')
    other.set_names(['ped_0000', 'ped_0001'])
    assert other.encode(10, **named(arrays(2, 3))) == a


def test_unchanged_names_come_back_as_the_same_tuple_and_changes_are_seen():
    writer, reader = ForceBatchWriter('host_000'), ForceBatchReader()
    sequence = (['a', 'b'], ['a', 'b'], ['a', 'b', 'c'], ['a', 'bb'], ['a', 'bb'], ['a'])
    previous = None
    for k, names in enumerate(sequence):
        writer.set_names(names)
        values = arrays(len(names), k)
        batch = reader.read(writer.encode(k, **named(values)))
        assert batch.names == tuple(names)
        assert np.array_equal(batch.continuous, values[2])
        if k > 0 and names == sequence[k - 1]:
            assert batch.names is previous
        previous = batch.names


def test_senders_are_cached_apart():
    reader = ForceBatchReader()
    one, two = ForceBatchWriter('host_000'), ForceBatchWriter('host_001')
    one.set_names(['ped_0000', 'ped_0001'])
    two.set_names(['ped_0002'])
    for _ in range(2):
        assert reader.read(one.encode(0, **named(arrays(2, 0)))).names == ('ped_0000', 'ped_0001')
        assert reader.read(two.encode(0, **named(arrays(1, 0)))).names == ('ped_0002',)


@pytest.mark.parametrize('frame_id', FRAME_IDS)
@pytest.mark.parametrize('joint', ('y', 'deck_lateral', 'deck_lateral_0'))
def test_the_deck_state_round_trips_through_rclpy(frame_id, joint):
    data = DeckWriter(frame_id, joint).encode(7_010_000_000, 0.0123, -0.25, 3.5e-3)
    msg = deserialize_message(data, JointTrajectory)
    assert msg.header.frame_id == frame_id and list(msg.joint_names) == [joint]
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 10_000_000)
    (point,) = msg.points
    assert (list(point.positions), list(point.velocities), list(point.accelerations)) \
        == ([0.0123], [-0.25], [3.5e-3])
    assert len(point.effort) == 0
    assert read_deck(data) == (7_010_000_000, 0.0123, -0.25, 3.5e-3)
    assert read_deck(serialize_message(msg)) == (7_010_000_000, 0.0123, -0.25, 3.5e-3)


def test_a_deck_message_from_another_writer_is_read_or_refused_without_a_point():
    msg = JointTrajectory(joint_names=['a', 'deck_lateral'])
    msg.header.stamp.sec = 2
    msg.points = [JointTrajectoryPoint(positions=[1.0, 2.0], velocities=[3.0, 4.0],
                                       accelerations=[5.0, 6.0], effort=[7.0, 8.0]),
                  JointTrajectoryPoint(positions=[9.0])]
    assert read_deck(serialize_message(msg)) == (2_000_000_000, 1.0, 3.0, 5.0)
    assert read_deck(serialize_message(JointTrajectory())) is None
    msg.points = [JointTrajectoryPoint(positions=[1.0], velocities=[2.0])]
    assert read_deck(serialize_message(msg)) is None


def test_named_fields_are_the_documented_joint_state_arrays():
    writer = ForceBatchWriter('host_000')
    writer.set_names(['ped_0000'])
    msg = deserialize_message(writer.encode(5, continuous=[1.5], impulsive=[-2.5], phase=[3.0]),
                              JointState)
    values = {'continuous': 1.5, 'impulsive': -2.5, 'phase': 3.0}
    assert {k: getattr(msg, f)[0] for k, f in BATCH_FIELDS.items()} == values


def test_per_walker_foot_force_round_trips():
    from geometry_msgs.msg import WrenchStamped
    msg = foot_force(WrenchStamped(), '/crowd/ped_0042', 3_000_000_010, continuous=10.0,
                     impulsive=-0.5)
    back = deserialize_message(serialize_message(msg), WrenchStamped)
    assert back.wrench.force.y == 10.0 and back.wrench.torque.y == -0.5
    assert read_foot_force(back) == ('ped_0042', 3_000_000_010, 10.0, -0.5)


def test_nodes_load_the_fastdds_profile_unless_the_user_set_one(monkeypatch):
    import xml.etree.ElementTree as ET

    from crowdbridge_protocol import qos
    ns = {'d': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ET.parse(qos.FASTDDS_PROFILE).getroot()
    period = root.find('.//d:data_writer/d:times/d:heartbeatPeriod', ns)
    assert int(period.find('d:sec', ns).text) == 0
    assert int(period.find('d:nanosec', ns).text) <= 100_000_000     # well within the drain
    for var in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'):
        monkeypatch.delenv(var, raising=False)
    qos.use_fastdds_profile()
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(qos.FASTDDS_PROFILE)
    monkeypatch.setenv('FASTRTPS_DEFAULT_PROFILES_FILE', '/somewhere/mine.xml')
    qos.use_fastdds_profile()
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == '/somewhere/mine.xml'


def test_a_stride_table_is_the_joint_trajectory_rclpy_reads():
    from crowdbridge_protocol import topics
    from pedestrian_node.host import stride_message
    k = len(topics.STRIDE_FIELDS)
    rows = np.arange(3 * k, dtype=float).reshape(3, k) / 7.0
    strides = [('ped_0001', rows[0]), ('walker_of_a_longer_name', rows[1]), ('p', rows[2])]
    msg = deserialize_message(stride_message(12_345_000_001, 'host_007', strides),
                              JointTrajectory)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_000_001)
    assert msg.header.frame_id == 'host_007'
    assert list(msg.joint_names) == [name for name, _ in strides]
    assert len(msg.points) == k
    for j, point in enumerate(msg.points):
        assert list(point.positions) == rows[:, j].tolist()
        assert not (list(point.velocities) or list(point.accelerations) or list(point.effort))
    assert deserialize_message(stride_message(0, 'h', []), JointTrajectory).joint_names == []


@pytest.mark.parametrize('walkers', [1, 2, 3])
@pytest.mark.parametrize('host', ['h', 'host_0', 'host_007'])
def test_a_stride_table_reads_back_whatever_its_names_do_to_the_alignment(walkers, host):
    # the points after the first are written as one block: true only if each starts
    # 4 bytes past a multiple of 8, whatever the lengths of the names before them
    from crowdbridge_protocol import topics
    from pedestrian_node.host import stride_message
    k = len(topics.STRIDE_FIELDS)
    rows = np.random.default_rng(walkers).normal(size=(walkers, k))
    for extra in range(8):
        strides = [('w' * (1 + extra + i), rows[i]) for i in range(walkers)]
        msg = deserialize_message(stride_message(1, host, strides), JointTrajectory)
        assert list(msg.joint_names) == [name for name, _ in strides]
        assert [list(p.positions) for p in msg.points] == rows.T.tolist()
        assert all(p.time_from_start.sec == p.time_from_start.nanosec == 0 for p in msg.points)


def test_a_scene_marker_array_written_as_cdr_is_what_rclpy_reads():
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import Marker, MarkerArray

    from crowdbridge_protocol import scene
    from crowdbridge_protocol.codec import encode_marker_array
    rng = np.random.default_rng(2)
    body = rng.uniform(0, 5, (7, 3))
    foot = rng.uniform(0, 5, (7, 3))
    fallen = np.array([0, 0, 1, 0, 0, 0, 1], dtype=bool)
    colour = scene.phase_colour(rng.uniform(0, 6.3, 7), fallen)
    markers = scene.walker_markers('host_003', body, foot, colour, fallen)
    markers += scene.deck_markers(0.012, np.linspace(0, 1, 5), np.linspace(0, 0.01, 5))
    msg = deserialize_message(encode_marker_array(12_345_678_901, 'world', markers),
                              MarkerArray)
    assert [m.ns for m in msg.markers] == ['walkers/host_003', 'legs/host_003',
                                           'feet/host_003', 'deck', 'deck_trace']
    bodies, legs, feet, deck, trace = msg.markers
    assert bodies.type == Marker.SPHERE_LIST and legs.type == Marker.LINE_LIST
    assert deck.type == Marker.CUBE and trace.type == Marker.LINE_STRIP
    assert bodies.header.frame_id == 'world'
    assert (bodies.header.stamp.sec, bodies.header.stamp.nanosec) == (12, 345_678_901)
    got = np.array([(p.x, p.y, p.z) for p in bodies.points])
    expect = body.copy()
    expect[fallen, 2] = 0.15                    # the fallen lie on the deck
    np.testing.assert_array_equal(got, expect)
    assert len(legs.points) == 2 * 5 and len(feet.points) == 5     # the fallen have none
    np.testing.assert_allclose([(c.r, c.g, c.b, c.a) for c in bodies.colors], colour,
                               rtol=1e-6)
    assert deck.pose.position.y == 0.012 and deck.scale.x == scene.DECK_LENGTH
    assert len(trace.points) == 5 and trace.points[-1].x == -0.5


def test_the_walkers_wrap_round_the_span_with_their_feet():
    from crowdbridge_protocol import scene
    body, foot = scene.place(np.array([0, 3]), np.array([scene.DECK_LENGTH + 1.0, 2.0]),
                             np.zeros(2), np.ones(2), np.array([scene.DECK_LENGTH + 0.6, 1.7]),
                             np.zeros(2))
    assert 0 <= body[0, 0] < scene.DECK_LENGTH and body[0, 0] - foot[0, 0] == pytest.approx(0.4)
    assert body[1, 0] == pytest.approx(3 * scene.SPACING + 2.0)
    assert scene.walker_number('/crowd/ped_0042') == 42


def test_the_scenes_colours_need_no_plotting_library_and_are_matplotlibs():
    from matplotlib.colors import hsv_to_rgb

    from crowdbridge_protocol import scene
    hue = np.concatenate([np.random.default_rng(4).uniform(0, 1, 2000), np.arange(6) / 6])
    ours = scene.hsv_to_rgb(hue, 0.8, 0.95)
    assert np.array_equal(ours, hsv_to_rgb(np.column_stack([hue, np.full(len(hue), 0.8),
                                                             np.full(len(hue), 0.95)])))
