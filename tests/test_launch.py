"""How runs are started: finding the nodes (pip and colcon), exit codes of the nodes."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import BIN, processes_in_domain

from crowdbridge_bringup import cli, launcher

ROOT = Path(__file__).parents[1]


def test_nodes_are_found_in_the_ament_index_first(tmp_path, monkeypatch):
    exe = tmp_path / 'lib' / 'bridge_node' / 'bridge_node'
    exe.parent.mkdir(parents=True)
    exe.write_text('#!/bin/sh\n')
    exe.chmod(0o755)
    index = tmp_path / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'bridge_node').write_text('')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    assert launcher.find_executable('bridge_node') == exe
    monkeypatch.delenv('AMENT_PREFIX_PATH')
    assert launcher.find_executable('bridge_node') == BIN / 'bridge_node'


def test_a_missing_node_executable_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    monkeypatch.setattr(sys, 'executable', str(tmp_path / 'python'))
    monkeypatch.setenv('PATH', str(tmp_path))
    with pytest.raises(launcher.LaunchError, match="cannot find the node executable "
                                                   "'crowd_recorder'.*source ros_ws"):
        launcher.find_executable('crowd_recorder')


def test_an_unexpected_exception_is_a_bug_with_its_traceback_not_bad_input(monkeypatch):
    def broken(args):
        raise ValueError('a bug, not the user\'s input')
    monkeypatch.setattr(cli, 'cmd_report', broken)
    with pytest.raises(ValueError, match='a bug'):
        cli.main(['report', 'anywhere'])


def _host_params(tmp_path, **host):
    values = {'walkers': ['ped_0000'], 'deck_natural_frequency': 6.47,
              'discovery_timeout': 1.0, **host}
    path = tmp_path / 'p.yaml'
    import yaml
    path.write_text(yaml.safe_dump({
        '/crowd/host': {'ros__parameters': values},
        '/crowd/ped_0000': {'ros__parameters': {'lateral_frequency': 6.4,
                                                'initial_phase': 0.0}}}))
    return path


@pytest.mark.parametrize('host, code, message', [
    ({'coupling_step': 0.0}, 2, 'coupling_step must be >= 1e-06 s'),
    ({'model': 'teleporter'}, 2, "unknown walker model 'teleporter'"),
    ({}, 3, 'the bridge (and recorder) were not connected'),
])
def test_a_host_tells_a_parameter_error_from_a_discovery_timeout(domain, tmp_path, host, code,
                                                                  message):
    r = subprocess.run([str(BIN / 'pedestrian_node'), '--ros-args', '--params-file',
                        str(_host_params(tmp_path, **host))], capture_output=True, text=True,
                       timeout=120, stdin=subprocess.DEVNULL)
    assert r.returncode == code, r.stderr
    assert message in r.stderr and r.stderr.count('\n') == 1, r.stderr


def test_the_colcon_route_builds_and_runs(domain, tmp_path):
    """colcon build --symlink-install in ros_ws, then crowdbridge from install/ as a ROS user."""
    colcon = BIN / 'colcon'
    if not colcon.exists():
        pytest.skip('colcon-common-extensions is not installed (requirements.txt has it)')
    ws = tmp_path / 'ws'
    (ws / 'src').mkdir(parents=True)
    for pkg in (ROOT / 'ros_ws' / 'src').iterdir():
        os.symlink(pkg.resolve(), ws / 'src' / pkg.name)
    build = subprocess.run([str(colcon), 'build', '--symlink-install', '--build-base',
                            str(tmp_path / 'build'), '--install-base', str(ws / 'install')],
                           cwd=ws, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout + build.stderr
    install = ws / 'install'
    exe = install / 'crowdbridge_bringup' / 'lib' / 'crowdbridge_bringup' / 'crowdbridge'
    assert exe.exists()
    out = tmp_path / 'rec'
    script = (f'source {install / "setup.bash"} && exec {exe} run --pedestrians 3 '
              f'--duration 100000 --record {out} --no-progress')
    p = subprocess.Popen(['bash', '-c', script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, stdin=subprocess.DEVNULL)
    try:
        from conftest import wait_for_deck_time
        assert wait_for_deck_time(0.5) >= 0.5
        started = [Path(open(f'/proc/{pid}/cmdline', 'rb').read().split(b'\0')[1].decode())
                   for pid in processes_in_domain(domain)
                   if b'--params-file' in open(f'/proc/{pid}/cmdline', 'rb').read()]
        p.send_signal(signal.SIGINT)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        p.kill()
    assert p.returncode == 130, stderr
    # every node was started from the workspace's install/, found in the ament index
    assert {s.name for s in started} == {'bridge_node', 'pedestrian_node', 'crowd_recorder'}
    assert all(install in s.parents for s in started), started
    assert (out / 'metadata.yaml').exists()
