"""A local mission stays on this host, seen from the outside.

a. While a lockstep ``fleet_mission run`` flies, every UDP/TCP socket of the orchestrator and of
   every node process (read from /proc: the processes' socket inodes in /proc/<pid>/net/*) is
   bound to a loopback address.
b. A listener in a separate network namespace, joined to this host by a veth pair with addresses of
   the test's own (10.x/30), on the mission's domain, with discovery towards this host: it sees no
   topic of a local mission. The same listener does see a ``--network multi-host`` mission that is
   allowed onto the veth (the switch works, and so does the listener). The namespace and the veth
   are created by the test and removed after it; nothing is sent anywhere but to loopback and the
   test's veth addresses. Skipped where network namespaces cannot be created (needs CAP_NET_ADMIN).
"""
import ipaddress
import json
import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from faults_helpers import MissionDomain, finish, fleet_mission_popen, scenario_file
from harness import SCRIPTS, children_by_parent

pytestmark = pytest.mark.ros

NODE_LABELS = ('fleet_mission.recorder', 'fleet_sim', 'nsb_supervisor', 'hand_position_controller')


# ---------------------------------------------------------------------------------------------- /proc
def _address(hex_address: str):
    """/proc/net/{udp,tcp}[6] local address 'HEX:PORT' -> (ip address, port)."""
    host, port = hex_address.split(':')
    raw = bytes.fromhex(host)
    # the kernel prints each 32-bit word in host (little-endian) order
    raw = b''.join(raw[k:k + 4][::-1] for k in range(0, len(raw), 4))
    return ipaddress.ip_address(raw), int(port, 16)


def sockets_of(pid: int):
    """{(protocol, ip address, port)} of the UDP and TCP sockets process ``pid`` holds."""
    inodes = set()
    try:
        fds = list(Path(f'/proc/{pid}/fd').iterdir())
    except OSError:
        return set()
    for fd in fds:
        try:
            target = os.readlink(fd)
        except OSError:              # closed meanwhile (e.g. the fd of this very listing)
            continue
        if target.startswith('socket:['):
            inodes.add(target[len('socket:['):-1])
    found = set()
    for protocol in ('udp', 'udp6', 'tcp', 'tcp6'):
        try:
            lines = Path(f'/proc/{pid}/net/{protocol}').read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if fields[9] in inodes:
                found.add((protocol, *_address(fields[1])))
    return found


def is_loopback(address) -> bool:
    mapped = getattr(address, 'ipv4_mapped', None)
    return (mapped or address).is_loopback


def descendants(root: int):
    children = children_by_parent()
    found, todo = [], [root]
    while todo:
        pid = todo.pop()
        found.append(pid)
        todo += children.get(pid, [])
    return found


def label_of(pid: int) -> str:
    try:
        cmdline = Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
    except OSError:
        return '?'
    return next((label for label in NODE_LABELS if label in cmdline),
                'orchestrator' if ' run ' in cmdline else cmdline[:60])


def test_the_socket_check_tells_a_socket_on_every_interface_from_a_loopback_one():
    """The check below can fail: a socket bound to 0.0.0.0 is not loopback (no traffic is sent)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as anywhere, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as local:
        anywhere.bind(('0.0.0.0', 0))
        local.bind(('127.0.0.1', 0))
        mine = {port: address for _, address, port in sockets_of(os.getpid())}
        assert not is_loopback(mine[anywhere.getsockname()[1]])
        assert is_loopback(mine[local.getsockname()[1]])


def test_every_socket_of_a_local_lockstep_mission_is_bound_to_loopback(tmp_path):
    scenario = scenario_file(tmp_path, **{'mission.duration_s': 150.0})
    out = tmp_path / 'run'
    mission = fleet_mission_popen(scenario, out)
    seen = {}                                        # pid -> (label, sockets)
    while mission.poll() is None:
        for pid in descendants(mission.pid):
            sockets = sockets_of(pid)
            if sockets:
                label, before = seen.get(pid, (label_of(pid), set()))
                seen[pid] = (label, before | sockets)
        time.sleep(0.1)
    stdout, stderr = finish(mission, 30)
    assert mission.returncode == 0, stdout + stderr
    labels = sorted(label for label, _ in seen.values())
    assert labels == sorted(['orchestrator', 'fleet_mission.recorder', 'fleet_sim', 'nsb_supervisor',
                             *['hand_position_controller'] * 3]), labels
    exposed = {label: sorted((p, str(a), port) for p, a, port in sockets if not is_loopback(a))
               for label, sockets in seen.values()}
    assert not any(exposed.values()), exposed


# ---------------------------------------------------------------------------------------------- netns
def _ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check, timeout=30)


def _free_subnet():
    """10.a.b.0/30 not on any interface of this host."""
    used = _ip('-o', 'addr').stdout
    while True:
        a, b = random.randrange(200, 250), random.randrange(0, 255)
        if f' 10.{a}.{b}.' not in used:
            return f'10.{a}.{b}.1', f'10.{a}.{b}.2'


@pytest.fixture
def netns():
    """(namespace, host address, namespace address) of a veth pair into a new network namespace."""
    tag = os.getpid() % 1_000_000
    name, host_if, ns_if = f'auvfleet{tag}', f'afh{tag}', f'afn{tag}'
    created = _ip('netns', 'add', name, check=False)
    if created.returncode != 0:
        pytest.skip(f'network namespaces are not available here (ip netns add: {created.stderr.strip()}); '
                    'run as root or with CAP_NET_ADMIN to check what another host sees')
    try:
        host_ip, ns_ip = _free_subnet()
        _ip('link', 'add', host_if, 'type', 'veth', 'peer', 'name', ns_if)
        _ip('link', 'set', ns_if, 'netns', name)
        _ip('addr', 'add', f'{host_ip}/30', 'dev', host_if)
        _ip('link', 'set', host_if, 'up')
        for args in (('addr', 'add', f'{ns_ip}/30', 'dev', ns_if), ('link', 'set', ns_if, 'up'),
                     ('link', 'set', 'lo', 'up')):
            _ip('netns', 'exec', name, 'ip', *args)
        yield name, host_ip, ns_ip
    finally:
        _ip('link', 'del', host_if, check=False)
        _ip('netns', 'del', name, check=False)


def udp_profile(path: Path, interfaces, peers, shm: bool) -> Path:
    """A Fast DDS profile: UDPv4 on ``interfaces`` only (and SHM), initial peers ``peers``."""
    whitelist = ''.join(f'<address>{a}</address>' for a in interfaces)
    locators = ''.join(f'<locator><udpv4><address>{a}</address></udpv4></locator>' for a in peers)
    shm_descriptor = '<transport_descriptor><transport_id>shm</transport_id><type>SHM</type></transport_descriptor>'
    path.write_text(f'''<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <transport_descriptors>
    <transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange><interfaceWhiteList>{whitelist}</interfaceWhiteList>
    </transport_descriptor>{shm_descriptor if shm else ''}
  </transport_descriptors>
  <participant profile_name="test" is_default_profile="true"><rtps>
    <userTransports><transport_id>udp</transport_id>{'<transport_id>shm</transport_id>' if shm else ''}</userTransports>
    <useBuiltinTransports>false</useBuiltinTransports>
    <builtin><initialPeersList>{locators}</initialPeersList></builtin>
  </rtps></participant>
</profiles></dds>
''')
    return path


def start_listener(netns, domain_id: int, profile: Path, until, timeout_s: float) -> subprocess.Popen:
    name, host_ip, _ = netns
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
               FASTRTPS_DEFAULT_PROFILES_FILE=str(profile), FASTDDS_DEFAULT_PROFILES_FILE=str(profile))
    return subprocess.Popen(['ip', 'netns', 'exec', name, sys.executable, str(SCRIPTS / 'netns_listener.py'),
                             str(timeout_s), '--until', *until], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


def listener_result(listener: subprocess.Popen) -> dict:
    if listener.poll() is None:
        listener.send_signal(signal.SIGINT)
    stdout, stderr = listener.communicate(timeout=30)
    lines = [line for line in stdout.splitlines() if line.startswith('{')]
    assert lines, stdout + stderr
    return json.loads(lines[-1])


def fly(scenario: Path, out: Path, env, network: str) -> subprocess.Popen:
    from fleet_mission.processes import find_executable
    return subprocess.Popen([find_executable('fleet_mission', 'fleet_mission'), 'run', str(scenario), '--out',
                             str(out), '--quiet', '--network', network], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def test_a_listener_on_another_network_sees_no_topic_of_a_local_mission_but_a_multi_host_one(
        netns, ros_domain, tmp_path):
    from fleet_analysis.topics import mission_topics as vehicle_topics
    _, host_ip, ns_ip = netns
    listener_profile = udp_profile(tmp_path / 'listener.xml', [ns_ip], [host_ip], shm=False)
    mission_topics = [t for t in vehicle_topics(['auv0', 'auv1', 'auv2']) if t != '/clock']   # /clock: counted
    domain = MissionDomain(ros_domain, tmp_path / 'locks')
    try:
        # The control: a multi-host mission allowed onto the veth (and loopback) is seen from there.
        mission_profile = udp_profile(tmp_path / 'mission.xml', ['127.0.0.1', host_ip], ['127.0.0.1', ns_ip],
                                      shm=True)
        env = dict(domain.env, FASTRTPS_DEFAULT_PROFILES_FILE=str(mission_profile),
                   FASTDDS_DEFAULT_PROFILES_FILE=str(mission_profile))
        listener = start_listener(netns, ros_domain, listener_profile, ['/fleet/status', '/auv0/odom'], 120)
        mission = fly(scenario_file(tmp_path, 'multi.yaml', **{'mission.duration_s': 200.0}), tmp_path / 'multi',
                      env, 'multi-host')
        seen = listener_result_when_done(listener, mission)
        assert {'/fleet/status', '/auv0/odom'} <= set(seen['topics']) and seen['clock_messages'] > 0, seen
        # A local mission, as long: nothing of it reaches the other namespace.
        listener = start_listener(netns, ros_domain, listener_profile, [], 300)
        mission = fleet_mission_popen(scenario_file(tmp_path, 'local.yaml', **{'mission.duration_s': 200.0}),
                                      tmp_path / 'local', env=domain.env)
        stdout, stderr = finish(mission, 300)
        assert mission.returncode == 0, stdout + stderr
        seen = listener_result(listener)
        assert not set(mission_topics) & set(seen['topics']) and seen['clock_messages'] == 0, seen
    finally:
        domain.close()


def listener_result_when_done(listener: subprocess.Popen, mission: subprocess.Popen) -> dict:
    """The listener's result once it has seen what it waits for (or timed out), then the mission's end."""
    try:
        listener.wait(timeout=150)
    except subprocess.TimeoutExpired:
        pass
    result = listener_result(listener)
    stdout, stderr = finish(mission, 300)
    assert mission.returncode == 0, stdout + stderr
    return result
