"""A rosbag2-compatible bag directory writer (storage ``mcap``), ROS-free.

A bag is a directory holding ``<name>_0.mcap`` and, once closed, ``metadata.yaml`` in rosbag2
version 9 format (as ROS 2 Jazzy writes it), so real ``ros2 bag info|play``, Foxglove, ``rosbags``
and ``mcap_ros2`` open it. Messages are the raw CDR bytes received (``raw=True``), written
unchanged; schemas are ``ros2msg`` texts built from the installed ``.msg`` files the way rosbag2
builds them (the type's own text, then each dependency after a line of 80 ``=`` and
``MSG: pkg/Name``). The MCAP file is chunked, and a chunk is ended at least every
``flush_period`` seconds, so a recorder killed without warning leaves a file that reads up to its
last chunk.

    writer = BagWriter('recordings/run1')
    writer.add_topic('/state', 'sensor_msgs/msg/JointState', [qos_profile_dict(...)])
    writer.write('/state', cdr_bytes, log_time_ns)
    writer.close()  # summary + metadata.yaml
"""

import json
import os
import re
import sys
import time

from mcap.writer import CompressionType, Writer
import yaml

__all__ = ['BagWriter', 'BagWriterError', 'bag_metadata', 'message_definition',
           'qos_profile_dict', 'qos_profiles_yaml', 'serialized_metadata', 'share_prefixes',
           'type_description_hash', 'write_metadata_yaml']

METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
DELIMITER = '=' * 80 + '\n'
DURATION_INFINITE_NS = 9223372036854775807  # RMW_DURATION_INFINITE

_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'))
# The first word of a line, an optional array suffix, then blank: a field's (or constant's) type,
# as rosbag2's local message definition source matches it.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_NAME = '[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_2 = re.compile(f'^({_NAME})/({_NAME})$')
_TYPE_3 = re.compile(f'^({_NAME})/({_NAME})/({_NAME})$')


class BagWriterError(RuntimeError):
    """The bag cannot be written as asked (message says why)."""


def share_prefixes():
    """Install prefixes to look for ``share/<pkg>/...`` in: AMENT_PREFIX_PATH, then sys.prefix."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    return prefixes


def _split_type(type_name):
    """('pkg', 'msg', 'Name') from 'pkg/msg/Name' or 'pkg/Name'."""
    match = _TYPE_3.match(type_name)
    if match:
        return match.groups()
    match = _TYPE_2.match(type_name)
    if match:
        return match.group(1), 'msg', match.group(2)
    raise BagWriterError(f'type name {type_name!r} is not of the form pkg/msg/Name')


def _find_share_file(package, namespace, name, ext, prefixes):
    for prefix in prefixes:
        path = os.path.join(prefix, 'share', package, namespace, name + ext)
        if os.path.isfile(path):
            return path
    return None


def message_definition(type_name, prefixes=None):
    """(encoding, text) of ``type_name``'s schema as rosbag2 stores it: ``ros2msg`` from the
    ``.msg`` files (dependencies appended, each once, depth first, in sorted order), else
    ``ros2idl`` from ``.idl`` files.

    Raises
    ------
    BagWriterError
        If no definition of the type (or of one of its dependencies) is installed.
    """
    prefixes = share_prefixes() if prefixes is None else prefixes
    try:
        return 'ros2msg', _full_text(type_name, '.msg', prefixes)
    except BagWriterError as msg_error:
        try:
            return 'ros2idl', DELIMITER + 'IDL: ' + type_name + '\n' + _full_text(
                type_name, '.idl', prefixes)
        except BagWriterError:
            raise msg_error from None


def _dependencies(text, ext, package):
    deps = set()
    if ext == '.msg':
        for match in _FIELD_TYPE.finditer(text):
            dep = match.group(1)
            if dep in _PRIMITIVES:
                continue
            deps.add(dep if '/' in dep else f'{package}/{dep}')
    else:
        for match in re.finditer(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)',
                                 text):
            deps.add(match.group(1))
    return sorted(deps)


def _full_text(root, ext, prefixes):
    seen = set()
    tag = 'MSG: ' if ext == '.msg' else 'IDL: '

    def load(type_name):
        package, namespace, name = _split_type(type_name)
        path = _find_share_file(package, namespace, name, ext, prefixes)
        if path is None:
            raise BagWriterError(
                f'no {ext} definition of {type_name} under share/{package}/{namespace}/ '
                f'in {os.pathsep.join(prefixes)}')
        with open(path, encoding='utf-8') as f:
            return f.read(), package

    def append(type_name, depth):
        if depth <= 0:
            raise BagWriterError(f'definition of {root} nests too deeply')
        text, package = load(type_name)
        result = text
        for dep in _dependencies(text, ext, package):
            if dep not in seen:
                seen.add(dep)
                result += '\n' + DELIMITER + tag + dep + '\n' + append(dep, depth - 1)
        return result

    return append(root, 50)


def type_description_hash(type_name, prefixes=None):
    """The RIHS01 type hash of ``type_name`` from ``share/PKG/msg/NAME.json``, or '' if none."""
    prefixes = share_prefixes() if prefixes is None else prefixes
    try:
        package, namespace, name = _split_type(type_name)
    except BagWriterError:
        return ''
    path = _find_share_file(package, namespace, name, '.json', prefixes)
    if path is None:
        return ''
    full_name = f'{package}/{namespace}/{name}'
    try:
        with open(path, encoding='utf-8') as f:
            hashes = json.load(f).get('type_hashes', [])
    except (OSError, ValueError):
        return ''
    return next((h.get('hash_string', '') for h in hashes if h.get('type_name') == full_name),
                '')


def _duration(ns):
    ns = DURATION_INFINITE_NS if ns is None else int(ns)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_profile_dict(history='unknown', depth=0, reliability='reliable',
                     durability='volatile', deadline_ns=None, lifespan_ns=None,
                     liveliness='automatic', liveliness_lease_duration_ns=None,
                     avoid_ros_namespace_conventions=False):
    """One offered QoS profile as rosbag2 (metadata version 9) serialises it: policies by their
    lower-case names (``keep_last``, ``reliable``, ``transient_local``, ``unknown``...), durations
    as ``{sec, nsec}`` (None: infinite)."""
    return {
        'history': str(history).lower(),
        'depth': int(depth),
        'reliability': str(reliability).lower(),
        'durability': str(durability).lower(),
        'deadline': _duration(deadline_ns),
        'lifespan': _duration(lifespan_ns),
        'liveliness': str(liveliness).lower(),
        'liveliness_lease_duration': _duration(liveliness_lease_duration_ns),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def qos_profiles_yaml(profiles):
    """The ``offered_qos_profiles`` string rosbag2 Jazzy writes (yaml-cpp block style), for the
    metadata and the MCAP channel."""
    lines = []
    for profile in profiles:
        first = True
        for key, value in profile.items():
            lead = '- ' if first else '  '
            first = False
            if isinstance(value, dict):
                lines.append(f'{lead}{key}:')
                lines.extend(f'    {k}: {v}' for k, v in value.items())
            elif isinstance(value, bool):
                lines.append(f'{lead}{key}: {"true" if value else "false"}')
            else:
                lines.append(f'{lead}{key}: {value}')
    return '\n'.join(lines)


def bag_metadata(topics, files, custom_data=None, ros_distro=ROS_DISTRO):
    """The ``rosbag2_bagfile_information`` mapping of a bag (version 9, fields in the order
    rosbag2 writes them).

    ``topics``: dicts of ``name, type, serialization_format, offered_qos_profiles`` (the
    serialised string), ``type_description_hash`` and ``message_count``, in the bag's order.
    ``files``: ``(relative path, first log time, last log time, message count)`` per file, in
    order (times None for a file without messages).
    """
    files = list(files)
    starts = [f[1] for f in files if f[1] is not None]
    ends = [f[2] for f in files if f[2] is not None]
    start = min(starts) if starts else 0
    duration = (max(ends) - start) if starts else 0
    count = sum(f[3] for f in files)
    return {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [{
            'topic_metadata': {
                'name': t['name'],
                'type': t['type'],
                'serialization_format': t['serialization_format'],
                'offered_qos_profiles': t['offered_qos_profiles'],
                'type_description_hash': t['type_description_hash'],
            },
            'message_count': t['message_count'],
        } for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f[0] for f in files],
        'files': [{
            'path': path,
            'starting_time': {'nanoseconds_since_epoch': first or 0},
            'duration': {'nanoseconds': (last - first) if first is not None else 0},
            'message_count': n,
        } for path, first, last, n in files],
        'custom_data': {str(k): str(v) for k, v in (custom_data or {}).items()},
        'ros_distro': ros_distro,
    }


def serialized_metadata(info):
    """The data of the ``rosbag2`` metadata record rosbag2 ends each MCAP file with."""
    return {'serialized_metadata': yaml.safe_dump(info, sort_keys=False,
                                                  default_flow_style=False)}


def write_metadata_yaml(folder, info, fsync=False):
    """Write ``folder/metadata.yaml`` of ``info`` (``bag_metadata``) through a temporary file
    and a rename, so that no reader sees half of one; with ``fsync``, on disk when it returns."""
    text = yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False,
                          default_flow_style=False, width=1000)
    tmp = os.path.join(folder, '.metadata.yaml.tmp')
    with open(tmp, 'w', encoding='utf-8') as f:
        f.write(text)
        if fsync:
            f.flush()
            os.fsync(f.fileno())
    os.replace(tmp, os.path.join(folder, 'metadata.yaml'))


class _Topic:
    __slots__ = ('name', 'type', 'channel_id', 'qos', 'hash', 'count')

    def __init__(self, name, type_name, channel_id, qos, type_hash):
        self.name = name
        self.type = type_name
        self.channel_id = channel_id
        self.qos = qos
        self.hash = type_hash
        self.count = 0


class BagWriter:
    """Write one rosbag2 bag directory (storage ``mcap``, serialization ``cdr``).

    Parameters
    ----------
    path : str
        The bag directory; it must not exist yet (like ``ros2 bag record -o``).
    compression : {'zstd', 'lz4', 'none'}
        MCAP chunk compression (rosbag2's ``compression_format`` stays empty: it names bag-level
        compression, which MCAP chunks are not).
    flush_period : float
        End the chunk in progress at least this often [s] (also on ``flush_if_due``).
    chunk_size : int
        End a chunk when it reaches this many bytes.
    custom_data : dict
        Strings stored as ``custom_data`` in metadata.yaml (more with ``set_custom_data``).
    """

    def __init__(self, path, compression='zstd', flush_period=0.5, chunk_size=768 * 1024,
                 custom_data=None):
        self.path = os.path.abspath(path)
        if os.path.exists(self.path):
            raise BagWriterError(f"Output folder '{path}' already exists.")
        kinds = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                 'none': CompressionType.NONE}
        if compression not in kinds:
            raise BagWriterError(f'compression {compression!r} is not one of {sorted(kinds)}')
        parent = os.path.dirname(self.path)
        self.file_name = os.path.basename(self.path) + '_0.mcap'
        try:
            os.makedirs(parent, exist_ok=True)
            os.mkdir(self.path)
        except OSError as exc:
            raise BagWriterError(f"cannot create output folder '{path}': {exc.strerror}") from None
        try:
            self._file = open(os.path.join(self.path, self.file_name), 'wb')
        except OSError as exc:  # e.g. a name too long once '_0.mcap' is added
            os.rmdir(self.path)  # made just now, empty: nothing is left behind
            raise BagWriterError(f"cannot create '{self.file_name[:40]}...' in '{path}': "
                                 f'{exc.strerror}') from None
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=kinds[compression])
        self._writer.start(profile='ros2', library='qc_bag.bag_writer (mcap python)')
        self._topics = {}
        self._schemas = {}
        self._prefixes = share_prefixes()
        self.flush_period = float(flush_period)
        self._next_flush = time.monotonic() + self.flush_period
        self._start = None
        self._end = None
        self.message_count = 0
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.closed = False

    def has_topic(self, name):
        return name in self._topics

    def add_topic(self, name, type_name, offered_qos_profiles=()):
        """Add a topic (a channel) of ROS type ``type_name`` ('pkg/msg/Name').

        ``offered_qos_profiles``: the publishers' profiles (``qos_profile_dict`` dicts) or an
        already-serialised string. Raises BagWriterError if the type's definition is missing.
        """
        if name in self._topics:
            raise BagWriterError(f'topic {name} was already added')
        if type_name not in self._schemas:
            encoding, text = message_definition(type_name, self._prefixes)
            self._schemas[type_name] = self._writer.register_schema(
                type_name, encoding, text.encode('utf-8'))
        qos = (offered_qos_profiles if isinstance(offered_qos_profiles, str)
               else qos_profiles_yaml(offered_qos_profiles))
        type_hash = type_description_hash(type_name, self._prefixes)
        channel_id = self._writer.register_channel(
            name, 'cdr', self._schemas[type_name],
            {'offered_qos_profiles': qos, 'topic_type_hash': type_hash})
        self._topics[name] = _Topic(name, type_name, channel_id, qos, type_hash)

    def write(self, topic, data, log_time_ns, publish_time_ns=None):
        """Write one message's serialized bytes, unchanged, received at ``log_time_ns`` and
        sent at ``publish_time_ns`` (default: when received), as rosbag2 Jazzy stores them."""
        entry = self._topics[topic]
        publish_time_ns = log_time_ns if publish_time_ns is None else publish_time_ns
        self._writer.add_message(entry.channel_id, log_time_ns, data, publish_time_ns,
                                 entry.count)
        entry.count += 1
        self.message_count += 1
        if self._start is None or log_time_ns < self._start:
            self._start = log_time_ns
        if self._end is None or log_time_ns > self._end:
            self._end = log_time_ns
        if time.monotonic() >= self._next_flush:
            self.flush()

    def flush_if_due(self):
        """End the chunk in progress if it is older than ``flush_period``."""
        if not self.closed and time.monotonic() >= self._next_flush:
            self.flush()

    def flush(self):
        """End the chunk in progress and push it to the file (readable after a crash)."""
        self._writer.flush()
        self._next_flush = time.monotonic() + self.flush_period

    def set_custom_data(self, key, value):
        self.custom_data[str(key)] = str(value)

    def metadata(self):
        """The ``rosbag2_bagfile_information`` mapping (field order as rosbag2 writes it)."""
        topics = [{'name': t.name, 'type': t.type, 'serialization_format': 'cdr',
                   'offered_qos_profiles': t.qos, 'type_description_hash': t.hash,
                   'message_count': t.count} for t in self._topics.values()]
        return bag_metadata(topics, [(self.file_name, self._start, self._end,
                                      self.message_count)], self.custom_data)

    def close(self):
        """Finish the MCAP file (summary, indexes) and write metadata.yaml. Idempotent."""
        if self.closed:
            return
        self.closed = True
        info = self.metadata()
        try:
            self._writer.add_metadata('rosbag2', serialized_metadata(info))
            self._writer.finish()
        finally:  # a failed finish (a full disk) must not keep the file, and its space, held
            self._file.close()
        write_metadata_yaml(self.path, info)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
