"""`crowdbridge run --live`: a real WebSocket client speaking Foxglove's protocol gets the deck."""

import json
import signal
import socket
import struct
import subprocess
import time

from conftest import crowdbridge_cmd
from rclpy.serialization import deserialize_message
from trajectory_msgs.msg import JointTrajectory

from crowdbridge_protocol import topics

#: what the Foxglove app offers: the SDK's subprotocol and the original ws-protocol's
SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
MESSAGE_DATA = 0x01


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def wait_for_listener(port, deadline):
    while True:
        try:
            with socket.create_connection(('127.0.0.1', port), timeout=1):
                return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def test_a_foxglove_client_subscribes_to_the_deck_and_decodes_it(domain, tmp_path):
    port = free_port()
    run = subprocess.Popen(crowdbridge_cmd(
        'run', '--model', 'biped', '--pedestrians', 4, '--duration', 600, '--live', port,
        '--scene-rate', 5, '--record', tmp_path / 'live', '--no-progress'),
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        from websockets.sync.client import connect
        wait_for_listener(port, time.monotonic() + 60)
        with connect(f'ws://127.0.0.1:{port}', subprotocols=SUBPROTOCOLS, open_timeout=10,
                     max_size=None) as ws:
            assert ws.subprotocol in SUBPROTOCOLS
            channels = {}
            served = {topics.DECK.name, topics.EVENTS.name, topics.SCENE.name}
            while not served <= set(channels):
                msg = json.loads(ws.recv(timeout=30))
                if msg['op'] == 'advertise':
                    channels.update({c['topic']: c for c in msg['channels']})
            deck = channels[topics.DECK.name]
            assert deck['encoding'] == 'cdr' and deck['schemaName'] == topics.DECK.type
            assert deck['schemaEncoding'] == 'ros2msg' and 'MSG: std_msgs/Header' in deck['schema']
            ws.send(json.dumps({'op': 'subscribe',
                                'subscriptions': [{'id': 7, 'channelId': deck['id']}]}))
            stamps = []
            while len(stamps) < 50:
                frame = ws.recv(timeout=30)
                if isinstance(frame, str):
                    continue
                op, sub, log_time = struct.unpack_from('<BIQ', frame)
                assert op == MESSAGE_DATA and sub == 7
                msg = deserialize_message(frame[13:], JointTrajectory)
                stamp = topics.stamp_to_ns(msg.header.stamp)
                assert stamp == log_time                # logged at its simulated time
                stamps.append(stamp)
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
        assert all(b - a >= 10_000_000 for a, b in zip(stamps, stamps[1:], strict=False))
    finally:
        run.send_signal(signal.SIGINT)
        try:
            run.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            run.kill()
            run.communicate()
    assert run.returncode == 130, run.stderr[-2000:]


def test_a_bad_live_port_is_refused(tmp_path):
    r = subprocess.run(crowdbridge_cmd('run', '--live', '70000', '--record', tmp_path / 'x'),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and 'a port is 1..65535' in r.stderr
    assert not (tmp_path / 'x').exists()
