"""The recording's files: split by size or duration as rosbag2 splits, read back whole."""

import subprocess
import sys

import numpy as np
import pytest
import yaml
from conftest import BIN

from crowdbridge_bringup.recorder import BagWriter, RecorderError, bag_files
from crowdbridge_protocol import topics
from crowdbridge_protocol.codec import DeckWriter, read_deck


def _write_deck(directory, seconds, **split):
    bag = BagWriter(directory, recorded=[topics.DECK], **split)
    writer = DeckWriter()
    steps = round(seconds / 0.01)
    for k in range(steps):
        bag.write(topics.DECK.name, bytes(writer.encode(k * 10_000_000, 1e-3 * np.sin(k / 7),
                                                        0.0, 0.0)))
    bag.close()
    return steps


def _read_all(directory):
    from rosbags.highlevel import AnyReader
    with AnyReader([directory]) as reader:
        return [read_deck(bytes(raw)) for _, _, raw in reader.messages()]


def test_a_recording_splits_by_duration_into_complete_files_listed_in_its_metadata(tmp_path):
    from mcap.reader import make_reader
    out = tmp_path / 'rec'
    steps = _write_deck(out, 3.0, max_bag_duration=1.0)
    files = bag_files(out)
    assert [f.name for f in files] == ['rec_0.mcap', 'rec_1.mcap', 'rec_2.mcap']
    info = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == steps
    assert [f['message_count'] for f in info['files']] == [100, 100, 100]
    assert [f['starting_time']['nanoseconds_since_epoch'] for f in info['files']] == \
        [0, 1_000_000_000, 2_000_000_000]
    # each file on its own: a whole MCAP with the deck's schema and channel
    for f in files:
        with open(f, 'rb') as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            assert [c.topic for c in summary.channels.values()] == [topics.DECK.name]
            assert summary.statistics.message_count == 100
    # read as one recording: every state once, in order
    states = _read_all(out)
    assert [s[0] for s in states] == [k * 10_000_000 for k in range(steps)]


def test_a_recording_splits_by_size_and_loses_nothing(tmp_path):
    whole, split = tmp_path / 'whole', tmp_path / 'split'
    _write_deck(whole, 5.0, compression='none')
    _write_deck(split, 5.0, compression='none', max_bag_size=20_000)
    files = bag_files(split)
    assert len(files) > 3 and bag_files(whole) == [whole / 'whole_0.mcap']
    # no file much past the limit: beyond it one message, the message index (16 bytes a
    # message) and the summary, as with rosbag2
    sizes = [f.stat().st_size for f in files]
    assert max(sizes) < 1.25 * 20_000 and min(sizes[:-1]) > 20_000
    assert _read_all(split) == _read_all(whole)


def test_split_limits_are_checked(tmp_path):
    with pytest.raises(RecorderError, match='max_bag_size'):
        BagWriter(tmp_path / 'bad', recorded=[topics.DECK], max_bag_size=-1)


def test_a_scenario_sets_the_split_and_refuses_a_negative_one(tmp_path):
    from crowdbridge_bringup import scenario
    from crowdbridge_bringup.scenario import SCENARIOS
    path = tmp_path / 's.yaml'
    text = (SCENARIOS / 'default.yaml').read_text().replace(
        'coupling_step: 0.01', 'coupling_step: 0.01\n    max_bag_duration: 300.0', 1)
    path.write_text(text)
    s = scenario.load(path)
    recorder = scenario.resolve(s, tmp_path / 'rec')['/crowd_recorder']['ros__parameters']
    assert recorder['max_bag_duration'] == 300.0 and recorder['max_bag_size'] == 0
    with pytest.raises(scenario.ScenarioError, match='max_bag_size'):
        s.with_overrides(max_bag_size=-5)


def test_a_scenario_sets_the_recorders_take_interval_and_refuses_one_outside_0_1_s(tmp_path):
    from crowdbridge_bringup import scenario
    from crowdbridge_bringup.scenario import SCENARIOS
    path = tmp_path / 's.yaml'
    path.write_text((SCENARIOS / 'default.yaml').read_text().replace(
        'coupling_step: 0.01', 'coupling_step: 0.01\n    record_take_interval: 0.02', 1))
    s = scenario.load(path)
    recorder = scenario.resolve(s, tmp_path / 'rec')['/crowd_recorder']['ros__parameters']
    assert recorder['take_interval'] == 0.02
    default = scenario.load(SCENARIOS / 'default.yaml')
    assert scenario.resolve(default, tmp_path / 'rec')['/crowd_recorder'][
        'ros__parameters']['take_interval'] == topics.RECORDER_TAKE_INTERVAL
    for bad in (-0.001, 1.5, float('nan')):
        with pytest.raises(scenario.ScenarioError, match='record_take_interval must be 0-1 s'):
            s.with_overrides(record_take_interval=bad)


def test_a_node_whose_teardown_hangs_leaves_with_exit_code_0_and_says_so():
    """The recorder's guard (``spinning.leave_within``): its bag closed, a teardown that
    hangs (here: a sleep) must not keep the process, nor fail it."""
    code = ('import time\n'
            'from crowdbridge_protocol.spinning import leave_within\n'
            "leave_within(0.2, 'crowd_recorder')\n"
            'time.sleep(600)\n')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0
    assert 'crowd_recorder: its teardown did not end in 0.2 s' in r.stderr
    quick = subprocess.run([sys.executable, '-c', code.replace('time.sleep(600)', 'pass')],
                           capture_output=True, text=True, timeout=120)
    assert quick.returncode == 0 and quick.stderr == ''     # an ended teardown: not a word


@pytest.mark.parametrize('interval', ['-0.5', '2.0', 'nan'])
def test_a_bad_take_interval_exits_2_with_one_message_and_writes_nothing(domain, tmp_path,
                                                                           interval):
    out = tmp_path / 'rec'
    r = subprocess.run([str(BIN / 'crowd_recorder'), '--ros-args', '-p', f'output:={out}',
                        '-p', f'take_interval:={interval}'],
                       capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert r.returncode == 2
    assert [line for line in r.stderr.splitlines() if line.strip()] == [
        f'crowd_recorder: error: take_interval must be 0-1 s, got {float(interval)!r}']
    assert not out.exists()
