"""The tuner drives a worker set on "another host": a Linux network namespace of its own.

The test makes a network namespace with only ``lo`` and one end of a veth pair (its own address
in a private /24), starts road, plant and controller in it (namespace ``/remote``), and runs the
tuner on this side with ``workers: ['/remote']``: both sides in one ROS domain with
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, as on several hosts (README, "Discovery and other
hosts").

Each side's Fast DDS profile (the project's profile plus a participant profile) turns off the
builtin transports (so no shared memory, which would reach across namespaces) and uses UDPv4 on
that side's veth address only, so discovery multicast goes over the veth and never out of the
machine's real interface. The test checks that this is what happened: the worker set's processes
are in the other namespace, every UDP socket of either side is bound to its veth address (or the
discovery multicast group), no shared-memory port of the domain appeared, and the episodes' state
stream went through the veth.

Needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN) and iproute2; skipped where ``ip netns add`` fails.
"""

import itertools
import math
import os
from pathlib import Path
import re
import subprocess
import time
import xml.etree.ElementTree as ET

import pytest
import yaml

from qc_client.processes import NodeProcess, ros_args, start_node
from qc_common.node_main import fastdds_profile
from qc_tuner.episode_spec import EpisodeSpec

# Domains 200..230 are this file's (conftest.py's are 10..99, test_ros2cli.py's 100..150).
DOMAIN_ID = 200 + os.getpid() % 31
WORKER = '/remote'
POPULATION, ITERATIONS = 4, 2
DISCOVERY_MULTICAST = '239.255.0.1'  # Fast DDS's default metatraffic multicast group
FASTDDS_NS = 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'
TRANSPORT_ID = 'qc_veth_udpv4'
# Variables that would send discovery elsewhere or change the transports the profile sets.
_DISCOVERY_VARIABLES = ('ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY', 'ROS_DISCOVERY_SERVER',
                        'ROS_SUPER_CLIENT', 'FASTDDS_BUILTIN_TRANSPORTS',
                        'FASTDDS_ENVIRONMENT_FILE')
_names = itertools.count()


def _ip(*args, check=True):
    out = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=10)
    if check and out.returncode != 0:
        raise AssertionError(f'ip {" ".join(args)} failed: {out.stderr.strip()}')
    return out


def _free_subnet() -> str:
    """A 10.213.N.0/24 that no address or route of this host uses yet: '10.213.N'."""
    taken = _ip('-o', '-4', 'addr').stdout + _ip('-4', 'route', 'show', 'table', 'all').stdout
    for i in range(250):
        prefix = f'10.213.{(os.getpid() + i) % 250 + 1}'
        if f'{prefix}.' not in taken:
            return prefix
    raise AssertionError('no free 10.213.N.0/24 subnet for the veth pair')


@pytest.fixture
def netns():
    """A network namespace with lo and one end of a veth pair (.2), the other end here (.1)."""
    tag = f'{os.getpid()}{next(_names)}'
    name, host_if, ns_if = f'qc_tuner_test_{tag}', f'qch{tag}', f'qcn{tag}'
    try:
        added = subprocess.run(['ip', 'netns', 'add', name], capture_output=True, text=True,
                               timeout=10)
    except FileNotFoundError:
        pytest.skip('iproute2 (the ip command) is not installed: cannot create a network '
                    'namespace')
    if added.returncode != 0:
        pytest.skip(f'cannot create a network namespace (needs root / CAP_SYS_ADMIN): '
                    f'ip netns add: {added.stderr.strip()}')
    try:
        prefix = _free_subnet()
        host_addr, ns_addr = f'{prefix}.1', f'{prefix}.2'
        _ip('link', 'add', host_if, 'type', 'veth', 'peer', 'name', ns_if, 'netns', name)
        _ip('addr', 'add', f'{host_addr}/24', 'dev', host_if)
        _ip('link', 'set', host_if, 'up')
        _ip('-n', name, 'addr', 'add', f'{ns_addr}/24', 'dev', ns_if)
        _ip('-n', name, 'link', 'set', ns_if, 'up')
        _ip('-n', name, 'link', 'set', 'lo', 'up')
        yield {'name': name, 'host_if': host_if, 'ns_if': ns_if, 'host_addr': host_addr,
               'ns_addr': ns_addr}
    finally:
        _ip('netns', 'delete', name, check=False)  # takes its veth end, and so the pair, along
        if _ip('link', 'show', host_if, check=False).returncode == 0:
            _ip('link', 'delete', host_if, check=False)


@pytest.fixture
def processes(netns):
    """Processes of the test, stopped (SIGINT to their process group) before the netns goes."""
    started = []
    yield started
    for process in reversed(started):
        process.stop()


def veth_profile(address: str, path) -> str:
    """The project's Fast DDS profile plus a default participant profile: no builtin transports
    (no shared memory), UDPv4 on ``address`` only. Written to ``path``; returns it."""
    ET.register_namespace('', FASTDDS_NS)

    def q(tag):
        return f'{{{FASTDDS_NS}}}{tag}'

    tree = ET.parse(fastdds_profile())
    profiles = tree.getroot().find(q('profiles'))
    assert profiles is not None, f'{fastdds_profile()} has no <profiles>'
    for tag in ('participant', 'transport_descriptors'):
        assert profiles.find(q(tag)) is None, (
            f'{fastdds_profile()} now has a <{tag}>: merge it into veth_profile() here')
    descriptors = ET.Element(q('transport_descriptors'))
    descriptor = ET.SubElement(descriptors, q('transport_descriptor'))
    ET.SubElement(descriptor, q('transport_id')).text = TRANSPORT_ID
    ET.SubElement(descriptor, q('type')).text = 'UDPv4'
    ET.SubElement(ET.SubElement(descriptor, q('interfaceWhiteList')), q('address')).text = address
    profiles.insert(0, descriptors)  # defined before the participant that names it
    participant = ET.SubElement(profiles, q('participant'), profile_name='qc_veth_participant',
                                is_default_profile='true')
    rtps = ET.SubElement(participant, q('rtps'))
    ET.SubElement(ET.SubElement(rtps, q('userTransports')), q('transport_id')).text = TRANSPORT_ID
    ET.SubElement(rtps, q('useBuiltinTransports')).text = 'false'
    ET.indent(tree)
    tree.write(path, encoding='UTF-8', xml_declaration=True)
    return str(path)


def side_env(ros_env, profile: str, log_dir) -> dict:
    env = {k: v for k, v in ros_env.items() if k not in _DISCOVERY_VARIABLES}
    env.update(ROS_DOMAIN_ID=str(DOMAIN_ID), ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
               RMW_IMPLEMENTATION='rmw_fastrtps_cpp', FASTRTPS_DEFAULT_PROFILES_FILE=profile,
               ROS_LOG_DIR=str(log_dir))
    return env


def udp_sockets(pids, netns_name=None) -> dict:
    """pid -> local addresses of its UDP sockets (``ss``, in ``netns_name`` if given)."""
    command = ['ss', '-H', '-uanp']
    if netns_name:
        command = ['ip', 'netns', 'exec', netns_name, *command]
    out = subprocess.run(command, capture_output=True, text=True, timeout=10, check=True).stdout
    sockets = {pid: [] for pid in pids}
    for line in out.splitlines():
        fields = line.split()
        for pid in map(int, re.findall(r'pid=(\d+),', line)):
            if pid in sockets:
                sockets[pid].append(fields[3].rsplit(':', 1)[0])
    return sockets


def wait_for_sockets(pids, netns_name, timeout_sec=20.0) -> dict:
    """Poll until every process in ``pids`` has its DDS participant's UDP sockets open."""
    deadline = time.monotonic() + timeout_sec
    while True:
        sockets = udp_sockets(pids, netns_name)
        if all(len(addresses) >= 3 for addresses in sockets.values()):
            return sockets
        if time.monotonic() > deadline:
            return sockets
        time.sleep(0.1)


def shm_ports(domain_id: int) -> set:
    """Fast DDS shared-memory ports of the domain (``/dev/shm/fastrtps_port<port>``)."""
    first = 7400 + 250 * domain_id
    ports = set()
    for name in os.listdir('/dev/shm') if os.path.isdir('/dev/shm') else ():
        match = re.fullmatch(r'fastrtps_port(\d+)', name)
        if match and first <= int(match.group(1)) < first + 250:
            ports.add(int(match.group(1)))
    return ports


def veth_counters(interface: str) -> dict:
    base = f'/sys/class/net/{interface}/statistics'
    return {name: int(Path(base, name).read_text())
            for name in ('rx_bytes', 'tx_bytes', 'rx_packets', 'tx_packets')}


def test_tuner_drives_a_worker_set_in_another_network_namespace(netns, processes, ros_env,
                                                                 tmp_path):
    ns = netns['name']
    # The namespace reaches nothing but the veth; this host reaches it only through the veth.
    links = {line.split(': ')[1].split('@')[0]
             for line in _ip('-n', ns, '-o', 'link', 'show').stdout.splitlines()}
    assert links == {'lo', netns['ns_if']}
    assert f'dev {netns["host_if"]}' in _ip('route', 'get', netns['ns_addr']).stdout
    assert _ip('-n', ns, '-4', 'route', 'show', 'default').stdout.strip() == ''

    shm_before = shm_ports(DOMAIN_ID)
    remote_env = side_env(ros_env, veth_profile(netns['ns_addr'], tmp_path / 'fastdds_ns.xml'),
                          tmp_path / 'ros_log_ns')
    host_env = side_env(ros_env, veth_profile(netns['host_addr'], tmp_path / 'fastdds_host.xml'),
                        tmp_path / 'ros_log_host')

    # The worker set, inside the namespace (ip netns exec execs ros2, which execs the node).
    remote = []
    for package, executable, params in (('qc_road', 'road', {}),
                                        ('qc_plant', 'plant', {'autostart': False}),
                                        ('qc_controller', 'controller', {})):
        log_path = tmp_path / f'remote_{executable}.log'
        with open(log_path, 'w') as log:
            popen = subprocess.Popen(
                ['ip', 'netns', 'exec', ns, 'ros2', 'run', package, executable,
                 *ros_args(WORKER, params)],
                stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=remote_env,
                start_new_session=True)
        remote.append(NodeProcess(executable, popen, str(log_path)))
        processes.append(remote[-1])
    remote_pids = [node.process.pid for node in remote]

    # Their participants use the veth address only (this also proves the generated profile is
    # one Fast DDS takes, before anything on this side uses the SUBNET range).
    sockets = wait_for_sockets(remote_pids, ns)
    for node in remote:
        assert node.process.poll() is None, f'{node.name} exited:\n{node.log()}'
        addresses = set(sockets[node.process.pid])
        assert addresses and addresses <= {netns['ns_addr'], DISCOVERY_MULTICAST}, (
            f'{node.name} has UDP sockets on {sorted(addresses)}, not only on '
            f'{netns["ns_addr"]}:\n{node.log()}')
    in_netns = set(map(int, _ip('netns', 'pids', ns).stdout.split()))
    assert set(remote_pids) <= in_netns, f'{remote_pids} not all in netns {ns}: {in_netns}'
    own_netns = os.readlink('/proc/self/ns/net')
    assert all(os.readlink(f'/proc/{pid}/ns/net') != own_netns for pid in remote_pids)

    # The tuner, on this side of the veth.
    counters_before = veth_counters(netns['host_if'])
    output = tmp_path / 'res.yaml'
    tuner = start_node('qc_tuner', 'tuner', ros_args(parameters={
        'workers': [WORKER], 'population': POPULATION, 'iterations': ITERATIONS,
        'output': str(output), 'record_best': False}), str(tmp_path / 'tuner.log'), host_env)
    processes.append(tuner)
    assert tuner.wait_for_output('worker set(s) ready', 40.0), tuner.log()
    assert tuner.process.poll() is None, f'the tuner ended before its episodes:\n{tuner.log()}'
    tuner_addresses = set(udp_sockets([tuner.process.pid])[tuner.process.pid])
    assert tuner_addresses and tuner_addresses <= {netns['host_addr'], DISCOVERY_MULTICAST}, (
        f'the tuner has UDP sockets on {sorted(tuner_addresses)}, not only on '
        f'{netns["host_addr"]}')
    try:
        returncode = tuner.process.wait(timeout=45.0)
    except subprocess.TimeoutExpired:
        returncode = None
    remote_logs = '\n'.join(f'--- {node.name}:\n{node.log()[-2000:]}' for node in remote)
    assert returncode == 0, f'tuner: exit {returncode}\n{tuner.log()}\n{remote_logs}'
    assert f'1 worker set(s) ready: {WORKER}' in tuner.log(), tuner.log()
    counters = veth_counters(netns['host_if'])
    assert shm_ports(DOMAIN_ID) <= shm_before, 'a process of the test used shared memory'

    result = yaml.safe_load(output.read_text())
    assert len(result['best_gains']) == 4
    assert all(math.isfinite(k) for k in result['best_gains'])
    assert math.isfinite(result['best_itse']) and result['best_itse'] > 0.0
    assert result['episodes_scored'] == POPULATION * ITERATIONS
    assert result['workers']['used'] == [WORKER] and result['workers']['dropped'] == []
    assert {episode['worker'] for episode in result['episodes']} == {WORKER}

    # Every episode's states (z1, z2, zr and their rates: 48 bytes at least) came over the veth.
    states = POPULATION * ITERATIONS * (EpisodeSpec().steps + 1)
    received = counters['rx_bytes'] - counters_before['rx_bytes']
    assert received >= states * 48, f'{received} bytes came over the veth for {states} states'
    assert counters['tx_packets'] > counters_before['tx_packets']
    for node in remote:
        assert node.process.poll() is None, f'{node.name} exited:\n{node.log()}'
