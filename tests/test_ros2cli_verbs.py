"""``ros2 interface|pkg|service``, ``topic type|find|bw`` and ``param load|delete|list --filter``
of the stand-in print what ros2cli 0.32 (Jazzy) prints, with its exit statuses.

One demo node (tests/support/ros2cli_demo_node.py: parameters, /state at 50 Hz, parameter
services) runs for the whole module in a domain of its own; helpers and domains come from
tests/support/ros2cli.py. Independent commands of a test run at the same time (each in its own
session), which keeps the module quick.
"""

import os
from pathlib import Path
import re
import subprocess

import pytest
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from support.ros2cli import (
    ROOT,
    ROS2,
    needs_stand_in,
    ok,
    one_line_error,
    poll,
    poll_lines,
    ros2cli_env,
    spawn,
    start_demo,
    stop,
)

pytestmark = needs_stand_in

# The demo node's services, as rclpy offers them (ros2service/verb/list.py: sorted names).
DEMO_SERVICES = {
    '/demo/describe_parameters': 'rcl_interfaces/srv/DescribeParameters',
    '/demo/get_parameter_types': 'rcl_interfaces/srv/GetParameterTypes',
    '/demo/get_parameters': 'rcl_interfaces/srv/GetParameters',
    '/demo/get_type_description': 'type_description_interfaces/srv/GetTypeDescription',
    '/demo/list_parameters': 'rcl_interfaces/srv/ListParameters',
    '/demo/set_parameters': 'rcl_interfaces/srv/SetParameters',
    '/demo/set_parameters_atomically': 'rcl_interfaces/srv/SetParametersAtomically',
}
WAITING = 'waiting for service to become available...'


@pytest.fixture(scope='module')
def ros_env(tmp_path_factory):
    """One domain for the module (see :func:`ros2cli_env`)."""
    return ros2cli_env(tmp_path_factory.mktemp('ros2cli_verbs'))


@pytest.fixture(scope='module')
def demo(ros_env, tmp_path_factory):
    """The demo node ``/demo``, in the graph before the first test uses it."""
    proc = start_demo(ros_env, tmp_path_factory.mktemp('demo'))
    try:
        poll_lines(ros_env, ['node', 'list', '--spin-time', '0.5'], {'/demo'})
        yield proc
    finally:
        stop(proc)


def ros2_all(env, *commands, stdin=None, timeout=60.0):
    """Run several ``ros2`` command lines at once, each in its own session; their results.

    ``stdin``: text given to every command's standard input (else none: /dev/null).
    """
    procs = [subprocess.Popen([str(ROS2), *command], env=env, text=True,
                              stdin=subprocess.PIPE if stdin is not None else subprocess.DEVNULL,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              start_new_session=True) for command in commands]
    results = []
    try:
        for proc in procs:
            out, err = proc.communicate(stdin, timeout=timeout)
            results.append(subprocess.CompletedProcess(proc.args, proc.returncode, out, err))
    except subprocess.TimeoutExpired as e:
        stop(procs[len(results)])
        out, err = procs[len(results)].communicate()
        pytest.fail(f'{e.cmd} did not finish in {timeout} s:\n{out}\n{err}')
    finally:
        for proc in procs:
            stop(proc)
    return results


def ros2_until(env, commands, outputs):
    """Run the commands at once, again until their stdouts are ``outputs``; their results.

    Each process discovers the graph afresh; a round that missed a peer is run again.
    """
    def round_done():
        results = ros2_all(env, *commands)
        return results if [r.stdout for r in results] == outputs else None
    return poll(round_done)


def failed_silently(result):
    """ros2cli's `topic type` / `service type` of an unknown name: status 1, nothing printed."""
    return (result.returncode, result.stdout, result.stderr) == (1, '', '')


# --- ros2 interface ---------------------------------------------------------------------------

def test_interface_show_prints_the_definition_and_nested_types(ros_env):
    # ros2interface/verb/show.py: the file's lines (rstripped); each nested message type under
    # its field, one tab deeper, without comments and blank lines unless --all-comments.
    header, no_comments, srv, all_comments = ros2_all(
        ros_env, ['interface', 'show', 'std_msgs/msg/Header'],
        ['interface', 'show', '--no-comments', 'rcl_interfaces/srv/GetParameters'],
        ['interface', 'show', 'std_srvs/srv/SetBool'],
        ['interface', 'show', '--all-comments', 'std_msgs/msg/Header'])
    assert ok(header) == (
        '# Standard metadata for higher-level stamped data types.\n'
        '# This is generally used to communicate timestamped data\n'
        '# in a particular coordinate frame.\n'
        '\n'
        '# Two-integer timestamp that is expressed as seconds and nanoseconds.\n'
        'builtin_interfaces/Time stamp\n'
        '\tint32 sec\n'
        '\tuint32 nanosec\n'
        '\n'
        '# Transform frame with which this data is associated.\n'
        'string frame_id\n')
    # A bare '#' has no comment text for rosidl_adapter's parser: ros2cli keeps that line.
    assert ok(no_comments) == (
        '#\n'
        'string[] names\n'
        '---\n'
        'ParameterValue[] values\n'
        '\tuint8 type\n\tbool bool_value\n\tint64 integer_value\n\tfloat64 double_value\n'
        '\tstring string_value\n\tbyte[] byte_array_value\n\tbool[] bool_array_value\n'
        '\tint64[] integer_array_value\n\tfloat64[] double_array_value\n'
        '\tstring[] string_array_value\n')
    assert ok(srv) == (
        'bool data # e.g. for hardware enabling / disabling\n'
        '---\n'
        'bool success   # indicate successful run of triggered service\n'
        'string message # informational, e.g. for error messages\n')
    lines = ok(all_comments).splitlines()
    stamp = lines.index('builtin_interfaces/Time stamp')
    assert lines[stamp + 1:stamp + 6] == [
        '\t# This message communicates ROS Time defined here:',
        '\t# https://design.ros2.org/articles/clock_and_time.html', '',
        '\t# The seconds component, valid over all int32 values.', '\tint32 sec']

    # '-' reads the type from a pipe (e.g. `ros2 topic type /chatter | ros2 interface show -`)
    [piped] = ros2_all(ros_env, ['interface', 'show', '--no-comments', '-'],
                       stdin='std_msgs/msg/String\n')
    assert ok(piped) == 'string data\n'


def test_interface_show_of_a_bad_name_fails_as_ros2cli(ros_env):
    # show.py returns the ValueError/LookupError text: stderr, status 1; argparse: status 2
    malformed, package, missing, empty = ros2_all(
        ros_env, ['interface', 'show', 'std_msgs/String'],
        ['interface', 'show', 'no_such_pkg/msg/Thing'],
        ['interface', 'show', 'std_msgs/msg/Nope'],
        ['interface', 'show', '-'], stdin='')
    one_line_error(malformed, 1,
                   "Invalid name 'std_msgs/String'. Expected three parts separated by '/'")
    assert malformed.stdout == ''
    one_line_error(package, 1, "Unknown package 'no_such_pkg'")
    share = Path(ROOT, '.venv', 'share', 'std_msgs', 'msg', 'Nope.idl')
    one_line_error(missing, 1, f"Could not find the interface '{share}'")
    assert empty.returncode == 2
    assert empty.stderr.splitlines()[-1] == \
        'ros2 interface show: error: the passed value is empty'


def test_interface_list_sections(ros_env):
    # ros2interface/verb/list.py: 'Messages:', 'Services:', 'Actions:' (this venv has no
    # actions), each name as '    pkg/kind/Name', packages and names sorted, hidden ('_') out
    every, messages, services_and_actions = ros2_all(
        ros_env, ['interface', 'list'], ['interface', 'list', '-m'],
        ['interface', 'list', '--only-actions', '-s'])
    lines = ok(every).splitlines()
    services, actions = lines.index('Services:'), lines.index('Actions:')
    assert lines[0] == 'Messages:' and actions == len(lines) - 1
    for section, kind in ((lines[1:services], 'msg'), (lines[services + 1:actions], 'srv')):
        assert section == sorted(section, key=lambda line: line.split('/')[::2])
        assert all(re.fullmatch(rf'    \w+/{kind}/[A-Za-z0-9]+', line) for line in section)
    assert {'    std_msgs/msg/String', '    sensor_msgs/msg/JointState'} <= \
        set(lines[1:services])
    assert {'    rcl_interfaces/srv/GetParameters', '    std_srvs/srv/SetBool'} <= \
        set(lines[services + 1:actions])
    assert ok(messages).splitlines() == lines[:services]
    # -s and -a print their sections in list.py's order, whatever the order given
    assert ok(services_and_actions).splitlines() == lines[services:]


# --- ros2 pkg ---------------------------------------------------------------------------------

def _indexed_packages(env):
    """``{package: prefix}`` from the ament index markers, first prefix of the path wins."""
    packages = {}
    for prefix in env['AMENT_PREFIX_PATH'].split(os.pathsep):
        index = Path(prefix, 'share', 'ament_index', 'resource_index', 'packages')
        for marker in sorted(index.iterdir()) if index.is_dir() else ():
            packages.setdefault(marker.name, prefix)
    return packages


def test_pkg_list_executables_prefix(ros_env):
    packages = _indexed_packages(ros_env)
    listing, bag, full, every, prefix, share, unknown_exe, unknown_prefix = ros2_all(
        ros_env, ['pkg', 'list'], ['pkg', 'executables', 'qc_bag'],
        ['pkg', 'executables', '--full-path', 'qc_bag'], ['pkg', 'executables'],
        ['pkg', 'prefix', 'qc_plant'], ['pkg', 'prefix', '--share', 'qc_plant'],
        ['pkg', 'executables', 'no_such_pkg'], ['pkg', 'prefix', 'no_such_pkg'])
    assert ok(listing).splitlines() == sorted(packages)
    # ros2pkg/verb/executables.py: "<package> <executable>", sorted by path
    lib = Path(packages['qc_bag'], 'lib', 'qc_bag')
    executables = sorted(p for p in lib.iterdir() if p.is_file() and os.access(p, os.X_OK))
    assert {'record', 'replay'} <= {p.name for p in executables}
    assert ok(bag) == ''.join(f'qc_bag {p.name}\n' for p in executables)
    assert ok(full) == ''.join(f'{p}\n' for p in executables)
    lines = ok(every).splitlines()
    assert {'qc_bag record', 'qc_controller controller', 'qc_plant plant',
            'qc_road road'} <= set(lines)
    assert [line.split()[0] for line in lines] == sorted(line.split()[0] for line in lines)
    assert ok(prefix) == f"{ROOT / 'install' / 'qc_plant'}\n"
    assert ok(share) == f"{ROOT / 'install' / 'qc_plant' / 'share' / 'qc_plant'}\n"
    # executables.py raises RuntimeError, prefix.py returns PACKAGE_NOT_FOUND: status 1
    one_line_error(unknown_exe, 1, "Package 'no_such_pkg' not found")
    assert (unknown_prefix.returncode, unknown_prefix.stdout, unknown_prefix.stderr) == \
        (1, '', 'Package not found\n')


# --- ros2 topic type|find|bw ------------------------------------------------------------------

def test_topic_type_and_find(ros_env, demo):
    # ros2topic/verb/type.py: the types of the topic named exactly so (no name expansion);
    # else status 1 and no output. find.py: the topics whose types include the full type name.
    results = ros2_until(ros_env, [
        ['topic', 'type', '/state', '--spin-time', '10'],
        ['topic', 'find', 'sensor_msgs/msg/JointState'],
        ['topic', 'find', '-c', 'std_msgs/msg/String'],
        ['topic', 'find', 'sensor_msgs/JointState'],
        ['topic', 'type', 'state', '--spin-time', '1'],
    ], ['sensor_msgs/msg/JointState\n', '/joint_command\n/state\n', '1\n', '', ''])
    assert all(r.returncode == 0 for r in results[:4]), results
    assert failed_silently(results[4]), results[4]


def test_topic_bw_reports_each_second_until_interrupted(ros_env, demo, tmp_path):
    # ros2topic/verb/bw.py: 'Subscribed to [TOPIC]', then each second the bandwidth over the
    # last --window messages and their mean/min/max serialized size, all in one unit (KB here:
    # ~140 B at 50 Hz); Ctrl-C: status 2.
    size = len(serialize_message(JointState(
        name=['sprung_mass', 'unsprung_mass', 'road'], position=[0.1, 0.2, 0.3],
        velocity=[1.0, 0.0, -1.5])))
    log = tmp_path / 'bw.log'
    proc = spawn([ROS2, 'topic', 'bw', '/state', '-w', '20'], ros_env, log)
    try:
        poll(lambda: log.read_text().count('Message size mean') >= 2)
    finally:
        assert stop(proc) == 2
    text = log.read_text()
    assert text.startswith('Subscribed to [/state]\n') and 'Traceback' not in text
    kb = re.escape(f'{size / 1000:.2f} KB')
    reports = re.findall(rf'^(\d+\.\d\d) KB/s from (\d+) messages\n'
                         rf'\tMessage size mean: {kb} min: {kb} max: {kb}$', text, re.MULTILINE)
    assert len(reports) == text.count('Message size mean') >= 2, text
    assert all(1.0 < float(rate) < 20.0 and int(count) <= 20 for rate, count in reports)
    assert reports[-1][1] == '20'


# --- ros2 service -----------------------------------------------------------------------------

def test_service_list_and_type(ros_env, demo):
    # ros2service/verb/list.py and type.py; the CLI's own (hidden) node is left out; type of
    # an unknown (or relative) name: status 1, no output
    typed = ''.join(f'{name} [{kind}]\n' for name, kind in sorted(DEMO_SERVICES.items()))
    results = ros2_until(ros_env, [
        ['service', 'list'], ['service', 'list', '-t'], ['service', 'list', '-c'],
        ['service', 'type', '/demo/get_parameters'], ['service', 'type', '/demo/nope'],
        ['service', 'type', 'demo/get_parameters'],
    ], [''.join(f'{name}\n' for name in sorted(DEMO_SERVICES)), typed, '7\n',
        'rcl_interfaces/srv/GetParameters\n', '', ''])
    assert all(r.returncode == 0 for r in results[:4]), results
    assert failed_silently(results[4]) and failed_silently(results[5]), results[4:]


def test_service_call_prints_request_and_response(ros_env, demo, tmp_path):
    # ros2service/verb/call.py: 'requester: making request: %r\n', then 'response:\n%r\n'
    request = GetParameters.Request(names=['gain', 'sensor_ids'])
    response = GetParameters.Response(values=[
        ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.001),
        ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY, integer_array_value=[3, 7]),
    ])
    expected = f'requester: making request: {request!r}\n\nresponse:\n{response!r}\n\n'
    logs = {name: tmp_path / f'{name}.log' for name in ('repeated', 'absent')}
    procs = {  # -r: a call each 1/N s until Ctrl-C; an absent service: waited for until Ctrl-C
        'repeated': spawn([ROS2, 'service', 'call', '-r', '5', '/demo/get_parameters',
                           'rcl_interfaces/srv/GetParameters', '{names: [gain]}'],
                          ros_env, logs['repeated']),
        'absent': spawn([ROS2, 'service', 'call', '/demo/nope', 'std_srvs/srv/Empty'],
                        ros_env, logs['absent']),
    }
    try:
        given, piped = ros2_all(
            ros_env, ['service', 'call', '/demo/get_parameters',
                      'rcl_interfaces/srv/GetParameters', '{names: [gain, sensor_ids]}'],
            ['service', 'call', '--stdin', '/demo/get_parameters', 'rcl_interfaces/GetParameters'],
            stdin='names:\n- gain\n- sensor_ids\n')
        assert ok(given).removeprefix(WAITING + '\n') == expected
        assert ok(piped).removeprefix(WAITING + '\n') == expected
        poll(lambda: logs['repeated'].read_text().count('response:\n') >= 3)
        poll(lambda: logs['absent'].read_text() == WAITING + '\n')
    finally:
        codes = {name: stop(proc) for name, proc in procs.items()}
    assert codes == {'repeated': 2, 'absent': 2}
    assert 'Traceback' not in logs['repeated'].read_text() + logs['absent'].read_text()


def test_service_call_refusals(ros_env):
    # call.py's RuntimeErrors and returned strings: one line on stderr, status 1
    invalid, message, field, rate = ros2_all(
        ros_env, ['service', 'call', '/x', 'rcl_interfaces/srv/Nope'],
        ['service', 'call', '/x', 'std_msgs/msg/String'],
        ['service', 'call', '/x', 'std_srvs/srv/SetBool', '{bogus: true}'],
        ['service', 'call', '-r', '0', '/x', 'std_srvs/srv/Empty'])
    one_line_error(invalid, 1, 'The passed service type is invalid')
    one_line_error(message, 1, 'The passed type is not a service')
    one_line_error(field, 1, 'Failed to populate field: ')
    one_line_error(rate, 1, 'rate must be greater than zero')
    assert invalid.stdout == message.stdout == field.stdout == rate.stdout == ''


# --- ros2 param load|delete|list --filter -----------------------------------------------------

def test_param_load_sets_every_parameter_of_the_file(ros_env, demo, tmp_path):
    # ros2param/api load_parameter_file: 'Set parameter NAME successful' per parameter, refusals
    # on stderr with status 0; '/**' parameters first, left out with --no-use-wildcard
    params = tmp_path / 'demo.yaml'
    params.write_text('/**:\n  ros__parameters:\n    profile: bump\n'
                      '/demo:\n  ros__parameters:\n    limits:\n      max_force: 3000\n'
                      '    sensor_ids: [1]\n')
    refused = 'Set parameter sensor_ids failed: Trying to set a read-only parameter: sensor_ids.\n'
    without, loaded, missing, ghost = ros2_all(
        ros_env, ['param', 'load', '/demo', str(params), '--no-use-wildcard'],
        ['param', 'load', 'demo', str(params)],
        ['param', 'load', '/demo', str(tmp_path / 'missing.yaml')],
        ['param', 'load', '/ghost', str(params), '--timeout', '0.5'])
    assert (without.returncode, without.stdout, without.stderr) == \
        (0, 'Set parameter limits.max_force successful\n', refused)
    assert (loaded.returncode, loaded.stdout, loaded.stderr) == (
        0, 'Set parameter profile successful\nSet parameter limits.max_force successful\n',
        refused)
    one_line_error(missing, 1, 'missing.yaml')
    one_line_error(ghost, 1, 'Node not found')
    profile, force = ros2_all(ros_env, ['param', 'get', '/demo', 'profile'],
                              ['param', 'get', '/demo', 'limits.max_force'])
    assert ok(profile) == 'String value is: bump\n'
    assert ok(force) == 'Integer value is: 3000\n'


def test_param_delete_reports_the_refusal_with_status_0(ros_env, demo):
    # ros2param/verb/delete.py: sets NOT_SET; a refusal is 'Deleting parameter failed: REASON'
    # on stderr, status 0 (rclpy: declared parameters are static unless dynamically typed)
    static, read_only, ghost = ros2_all(
        ros_env, ['param', 'delete', '/demo', 'gain'], ['param', 'delete', 'demo', 'sensor_ids'],
        ['param', 'delete', '/ghost', 'gain', '--timeout', '0.5'])
    assert (static.returncode, static.stdout, static.stderr) == \
        (0, '', 'Deleting parameter failed: Static parameter cannot be undeclared\n')
    assert (read_only.returncode, read_only.stdout, read_only.stderr) == \
        (0, '', 'Deleting parameter failed: Trying to set a read-only parameter: sensor_ids.\n')
    one_line_error(ghost, 1, 'Node not found')


def test_param_list_filter_matches_from_the_start(ros_env, demo):
    # ros2param/verb/list.py: --filter keeps the names `re.match` accepts ('profile' holds an
    # 'l' but does not start with one); all nodes: a header per node with names left
    results = ros2_until(ros_env, [
        ['param', 'list', '/demo', '--filter', 'l'], ['param', 'list', '/demo', '--filter', 'zzz'],
        ['param', 'list', '--filter', 'gai'],
    ], ['  last_command\n  limits.max_force\n', '', '/demo:\n  gain\n'])
    assert all(r.returncode == 0 for r in results), results


def test_bad_arguments_of_the_new_verbs(ros_env):
    # argparse's own report, as in ros2cli: usage, then `PROG: error: ...`, status 2
    cases = [
        (['topic', 'bw', '/state', '-w', '0'], 'ros2 topic bw', 'positive integer'),
        (['service', 'call', '/x'], 'ros2 service call',
         'the following arguments are required: service_type'),
        (['service', 'call', '/x', 'std_srvs/srv/Empty', '{}', '--stdin'], 'ros2 service call',
         'not allowed with'),
        (['param', 'load', '/demo'], 'ros2 param load',
         'the following arguments are required: parameter_file'),
        (['param', 'list', '--filter', '('], 'ros2 param list', 'argument --filter: '),
        (['pkg', 'prefix'], 'ros2 pkg prefix',
         'the following arguments are required: package_name'),
        (['interface', 'list', '-x'], 'ros2', 'unrecognized arguments: -x'),
        # type.py has no node options (ros2cli's daemon answers it at once)
        (['service', 'type', '/x', '--spin-time', '1'], 'ros2',
         'unrecognized arguments: --spin-time 1'),
    ]
    results = ros2_all(ros_env, *[args for args, _, _ in cases])
    for (_, prog, text), result in zip(cases, results):
        assert result.returncode == 2 and 'Traceback' not in result.stderr, result
        lines = result.stderr.splitlines()
        assert lines[0].startswith(f'usage: {prog} '), result.stderr
        assert lines[-1].startswith(f'{prog}: error: ') and text in lines[-1], result.stderr
