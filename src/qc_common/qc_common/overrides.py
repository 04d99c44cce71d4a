"""Parameters given at start that the node does not declare are refused: rclpy would ignore
them silently (``populaton:=6``, then a whole default tuning), so a typo would cost a user a
run. Read from the same arguments rcl reads: ``-p NAME:=VALUE`` (or ``NODE:NAME:=VALUE``) and
the entries of each ``--params-file`` for this very node (its name, or a pattern ending in its
name); entries for every node (``/**``) are shared by design and left alone."""

import difflib
import re

import yaml

from qc_common.startup import BadInput

__all__ = ['ROS_OWN', 'check_declared', 'flat_parameters', 'given_parameters', 'node_identity']


def _pattern_matches(key: str, fqn: str) -> bool:
    tokens = key.strip('/').split('/')
    regex = ''.join('(?:/[^/]+)*' if t == '**' else '/[^/]+' if t == '*' else '/' + re.escape(t)
                    for t in tokens)
    return re.fullmatch(regex, fqn) is not None


def _for_this_node(key: str, name: str, fqn: str) -> bool:
    """Whether a parameter file's ``key`` names this node itself (not every node)."""
    last = key.rstrip('/').split('/')[-1]
    if last != name:
        return False
    return key == name or _pattern_matches(key, fqn)


def flat_parameters(values, prefix='') -> dict:
    """``{name: value}`` of a parameter file's nested maps (``road: {seed: 1}``: road.seed),
    as rcl names them."""
    out = {}
    for key, value in (values or {}).items():
        if isinstance(value, dict):
            out.update(flat_parameters(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def _ros_arguments(argv):
    """``[(flag, value)]`` of the flags with a value in ``argv``'s ROS arguments."""
    pairs, ros, argv = [], False, list(argv)
    for i, token in enumerate(argv):
        if token == '--ros-args':
            ros = True
        elif token == '--':
            ros = False
        elif ros and token in ('-p', '--param', '-r', '--remap', '--params-file') \
                and i + 1 < len(argv):
            pairs.append(('-p' if token == '--param' else '-r' if token == '--remap' else token,
                          argv[i + 1]))
    return pairs


def node_identity(argv, default_name: str) -> tuple:
    """``(name, fully qualified name)`` of a node named ``default_name``, after the remaps of
    ``__node`` and ``__ns`` in ``argv`` (as rcl applies them)."""
    name, namespace = default_name, '/'
    for flag, value in _ros_arguments(argv):
        rule, _, target = value.partition(':=')
        node, _, what = rule.rpartition(':')
        if flag != '-r' or (node and node != default_name):
            continue
        if what == '__node':
            name = target
        elif what == '__ns':
            namespace = target if target.startswith('/') else '/' + target
    return name, namespace.rstrip('/') + '/' + name


def given_parameters(argv, name: str, fqn: str) -> list:
    """``[(parameter, where)]`` given to node ``name`` (fully qualified ``fqn``) in the ROS
    arguments of ``argv``."""
    given = []
    for flag, value in _ros_arguments(argv):
        if flag == '-p':
            node, _, parameter = value.split(':=', 1)[0].rpartition(':')
            if not node or node in (name, fqn):
                given.append((parameter, f'-p {value}'))
        elif flag == '--params-file':
            try:
                with open(value, encoding='utf-8') as f:
                    content = yaml.safe_load(f)
            except (OSError, yaml.YAMLError, UnicodeDecodeError):
                continue  # rcl says what is wrong with it
            for key, body in (content if isinstance(content, dict) else {}).items():
                if isinstance(key, str) and isinstance(body, dict) \
                        and _for_this_node(key, name, fqn):
                    given += [(parameter, f'--params-file {value} ({key})')
                              for parameter in flat_parameters(body.get('ros__parameters'))]
    return given


ROS_OWN = ('use_sim_time', 'start_type_description_service')
"""What rclpy declares on every node itself."""


def check_declared(argv, default_name: str, declare, help_command: str) -> None:
    """BadInput naming the first parameter given in ``argv`` to the node ``default_name`` (as
    remapped) that ``declare`` (its declaring function, run on a ``ParameterListing``) does not
    declare, with the closest declared name; ``help_command`` lists them all."""
    from qc_common.usage import ParameterListing

    listing = ParameterListing()
    declare(listing)
    declared = {name for name, _, _ in listing.parameters} | set(ROS_OWN)
    name, fqn = node_identity(argv, default_name)
    for parameter, where in given_parameters(argv, name, fqn):
        if parameter in declared:
            continue
        closest = difflib.get_close_matches(parameter, sorted(declared), n=1, cutoff=0.6)
        hint = f'did you mean {closest[0]!r}? ' if closest else ''
        raise BadInput(f'{parameter!r} ({where}) is not a parameter of {fqn}: {hint}'
                       f'`{help_command}` lists them')
