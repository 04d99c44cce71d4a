"""ROS messages to and from YAML, as rosidl_runtime_py does it for ros2cli.

Messages are walked through ``get_fields_and_field_types()`` (field order of the .msg file) and
``SLOT_TYPES``; arrays become lists, so ``sensor_msgs/JointState`` prints ``- 0.1`` lines.
"""

import array
from collections import OrderedDict
import importlib
import sys

import numpy
from rosidl_parser.definition import (
    AbstractNestedType,
    AbstractString,
    AbstractWString,
    Array,
    BasicType,
    BoundedSequence,
    NamespacedType,
)
import yaml

from qc_ros2cli.cli import CliError

_SEQUENCES = (list, tuple, array.array, numpy.ndarray)


class _Dumper(yaml.SafeDumper):
    """Safe YAML dumper that keeps the field order of an OrderedDict."""


_Dumper.add_representer(
    OrderedDict, lambda dumper, data: dumper.represent_mapping(
        'tag:yaml.org,2002:map', data.items()))


def get_message(type_name):
    """Import a message class from ``pkg/msg/Name`` (or ``pkg/Name``)."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts.insert(1, 'msg')
    if len(parts) != 3 or not all(parts) or parts[1] != 'msg':
        raise CliError('The passed message type is invalid')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (AttributeError, ImportError, ValueError):
        raise CliError('The passed message type is invalid') from None


def is_message(value):
    """True for a ROS message instance (as opposed to a field value)."""
    return hasattr(value, 'get_fields_and_field_types')


def message_to_yaml(msg, truncate_length=None, no_arr=False, no_str=False, flow_style=False):
    """A message as ros2 topic echo prints it (without the ``---`` separator)."""
    return yaml.dump(
        message_to_ordereddict(msg, truncate_length, no_arr, no_str), Dumper=_Dumper,
        allow_unicode=True, width=sys.maxsize, default_flow_style=flow_style)


def message_to_ordereddict(msg, truncate_length=None, no_arr=False, no_str=False):
    """A message as nested OrderedDicts of plain Python values, in field order."""
    return OrderedDict(
        (name, _convert(getattr(msg, name), slot_type, truncate_length, no_arr, no_str))
        for name, slot_type in _fields(msg))


def message_to_csv(msg, truncate_length=None, no_arr=False, no_str=False):
    """All fields of a message, recursively, separated by commas (ros2 topic echo --csv)."""
    return ','.join(
        _csv(getattr(msg, name), slot_type, truncate_length, no_arr, no_str)
        for name, slot_type in _fields(msg))


def _fields(msg):
    return zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES)


def _convert(value, slot_type, truncate_length, no_arr, no_str):
    if isinstance(value, bytes):
        return ''.join(chr(c) for c in _truncated(value, truncate_length)) + (
            '...' if _is_truncated(value, truncate_length) else '')
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        return value[:truncate_length] + '...' if _is_truncated(value, truncate_length) else value
    if isinstance(value, _SEQUENCES):
        if no_arr and slot_type is not None:
            return _abbreviate(value, slot_type)
        kind = tuple if isinstance(value, tuple) else list
        items = [_convert(v, None, truncate_length, no_arr, no_str)
                 for v in _truncated(value, truncate_length)]
        return kind(items + ['...'] if _is_truncated(value, truncate_length) else items)
    if isinstance(value, numpy.number):
        return value.item()
    if isinstance(value, (bool, int, float)):
        return value
    return message_to_ordereddict(value, truncate_length, no_arr, no_str)


def _csv(value, slot_type, truncate_length, no_arr, no_str):
    if isinstance(value, _SEQUENCES):
        if no_arr and slot_type is not None:
            return _abbreviate(value, slot_type)
        items = [_csv(v, None, truncate_length, no_arr, no_str)
                 for v in _truncated(value, truncate_length)]
        return ','.join(items + ['...'] if _is_truncated(value, truncate_length) else items)
    if isinstance(value, str) and no_str:
        return f'<string length: <{len(value)}>>'
    if isinstance(value, (str, bytes)):
        if _is_truncated(value, truncate_length):
            value = value[:truncate_length] + (b'...' if isinstance(value, bytes) else '...')
        return str(value)
    if isinstance(value, (bool, int, float, numpy.number)):
        return str(value)
    return message_to_csv(value, truncate_length, no_arr, no_str)


def _truncated(value, length):
    return value[:length] if length is not None else value


def _is_truncated(value, length):
    return length is not None and len(value) > length


def _type_name(value_type):
    if isinstance(value_type, BasicType):
        return value_type.typename
    if isinstance(value_type, AbstractString):
        return 'string'
    if isinstance(value_type, AbstractWString):
        return 'wstring'
    if isinstance(value_type, NamespacedType):
        return '/'.join(value_type.namespaced_name())
    return 'unknown'


def _abbreviate(value, slot_type):
    name = _type_name(slot_type.value_type)
    if isinstance(slot_type, Array):
        return f'<array type: {name}[{slot_type.size}]>'
    if isinstance(slot_type, BoundedSequence):
        return f'<sequence type: {name}[{slot_type.maximum_size}], length: {len(value)}>'
    return f'<sequence type: {name}, length: {len(value)}>'


def set_message_fields(msg, values, stamp_setters=None):
    """Fill ``msg`` from a YAML mapping, as ``ros2 topic pub`` does.

    ``header: auto`` and a ``builtin_interfaces/Time`` field set to ``now`` are not filled here:
    a setter taking a Time is appended to ``stamp_setters`` for each, to stamp every publish.
    Raises AttributeError, TypeError, ValueError or AssertionError on a bad value.
    """
    if not isinstance(values, dict):
        raise TypeError(
            f"Value '{values}' is expected to be a dictionary but is a {type(values).__name__}")
    slot_types = dict(_fields(msg))
    for name, value in values.items():
        if name not in slot_types:
            raise AttributeError(f"'{type(msg).__name__}' message has no field '{name}'")
        current = getattr(msg, name)
        slot_type = slot_types[name]
        if is_message(current):
            if _is_stamp_request(current, value) and stamp_setters is not None:
                stamp_setters.append(_stamp_setter(msg, name, current))
                continue
            submsg = type(current)()
            set_message_fields(submsg, value, stamp_setters)
            value = submsg
        elif isinstance(slot_type, AbstractNestedType) and isinstance(
                slot_type.value_type, NamespacedType):
            element_type = _import_type(slot_type.value_type)
            elements = []
            for item in value:
                elements.append(element_type())
                set_message_fields(elements[-1], item, stamp_setters)
            value = elements
        elif isinstance(current, array.array):
            value = array.array(current.typecode, value)
        elif isinstance(current, numpy.ndarray):
            value = numpy.array(value, dtype=current.dtype)
        elif type(value) is not type(current):
            value = type(current)(value)
        setattr(msg, name, value)


def _is_stamp_request(field, value):
    kind = f'{type(field).__module__}.{type(field).__name__}'
    return ((value == 'auto' and kind == 'std_msgs.msg._header.Header')
            or (value == 'now' and kind == 'builtin_interfaces.msg._time.Time'))


def _stamp_setter(msg, name, field):
    if type(field).__name__ == 'Header':
        return lambda stamp: setattr(field, 'stamp', stamp)
    return lambda stamp: setattr(msg, name, stamp)


def _import_type(namespaced_type):
    module = importlib.import_module('.'.join(namespaced_type.namespaces))
    return getattr(module, namespaced_type.name)
