"""Read rosbag2 bags (storage ``mcap``) and bare ``.mcap`` files, ROS-free.

    bag = open_bag('recordings/run1')       # a bag directory, or a bare .mcap file
    bag.topics['/state'].type               # 'sensor_msgs/msg/JointState'
    for topic, type_name, log_time_ns, data in bag.messages(topics=['/state']):
        ...                                  # data: the CDR bytes as recorded
    print(summary(bag))                      # what `ros2 bag info` prints

A bag directory is described by its ``metadata.yaml`` (rosbag2 version <= 9); a directory
without one (a recorder killed before closing) or a bare ``.mcap`` file is described from the
MCAP summary, or, for a file without summary, by reading it to its last complete record.
A missing or unreadable bag raises ValueError naming the path.
"""

from dataclasses import dataclass, field
import heapq
import os
import time

import yaml

__all__ = ['Bag', 'TopicInfo', 'check_mcap_file', 'format_file_size', 'format_time_point',
           'is_service_event_topic', 'open_bag', 'summary']


@dataclass
class TopicInfo:
    """One topic of a bag, as rosbag2 describes it."""

    name: str
    type: str
    serialization_format: str = 'cdr'
    offered_qos_profiles: str = ''
    type_description_hash: str = ''
    message_count: int = 0

    def qos_profiles(self):
        """The offered QoS profiles as a list of dicts (empty if none or unparseable)."""
        text = self.offered_qos_profiles
        if isinstance(text, list):
            return text
        if not text:
            return []
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            return []
        return value if isinstance(value, list) else []


@dataclass
class Bag:
    """A bag opened by :func:`open_bag` (nothing is kept open between calls)."""

    path: str
    files: list                       # absolute paths of the .mcap files, in bag order
    relative_file_paths: list         # as metadata.yaml names them
    storage_identifier: str = 'mcap'
    ros_distro: str = ''
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0
    topics: dict = field(default_factory=dict)   # name -> TopicInfo, in bag order
    custom_data: dict = field(default_factory=dict)
    version: int = 0
    truncated: bool = False           # its files hold less than was written (see truncation)
    truncation: str = ''              # why, in words ('' if not truncated)

    @property
    def end_time_ns(self):
        return self.starting_time_ns + self.duration_ns

    @property
    def bag_size(self):
        """Bytes on disk: every file of the directory (the file itself for a bare .mcap)."""
        if os.path.isdir(self.path):
            total = 0
            for entry in os.scandir(self.path):
                if entry.is_file():
                    total += entry.stat().st_size
            return total
        return os.path.getsize(self.path)

    def messages(self, topics=None, start_time_ns=None):
        """Yield ``(topic, type, log_time_ns, data)`` in log-time order (ties: file order).

        ``topics``: names to keep (None: all). ``start_time_ns``: skip messages logged before.
        Raises ValueError (naming the file) if a file cannot be read; a file whose end is torn
        (a killed recorder) yields what precedes the torn record.
        """
        wanted = None if topics is None else set(topics)
        streams = [_file_messages(p, wanted, start_time_ns, i) for i, p in enumerate(self.files)]
        if len(streams) == 1:
            for _, _, _, item in streams[0]:
                yield item
            return
        for _, _, _, item in heapq.merge(*streams):
            yield item


def _error(path, what):
    return ValueError(f"bag '{path}': {what}")


def open_bag(path):
    """Open a bag directory (``metadata.yaml`` + ``.mcap`` files) or a bare ``.mcap`` file.

    Raises
    ------
    ValueError
        If the path does not exist, is not a bag, or its metadata or files are unreadable.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise _error(path, 'does not exist')
    if os.path.isdir(path):
        meta_path = os.path.join(path, 'metadata.yaml')
        if os.path.lexists(meta_path):
            _check_regular(path, meta_path)
            return _from_metadata(path, meta_path)
        mcaps = sorted(n for n in os.listdir(path) if n.endswith('.mcap'))
        if not mcaps:
            raise _error(path, 'no metadata.yaml and no .mcap file in the directory')
        for name in mcaps:
            _check_regular(path, os.path.join(path, name))
        return _from_mcap_files(path, [os.path.join(path, n) for n in mcaps])
    if not path.endswith('.mcap'):
        raise _error(path, 'not a bag directory or an .mcap file')
    _check_regular(path, path)
    return _from_mcap_files(path, [path])


def _check_regular(path, file_path):
    """A bag's file must be a regular file: reading a FIFO or a device would never end."""
    if not os.path.isfile(file_path):
        what = 'a folder' if os.path.isdir(file_path) else 'not a regular file'
        name = 'it' if file_path == path else repr(os.path.basename(file_path))
        raise _error(path, f'{name} is {what} (a FIFO or a device is never read)')


def check_mcap_file(path, file_path):
    """Raise ValueError naming it unless ``file_path`` (a file of the bag ``path``, or ``path``
    itself) is a regular file that starts with the MCAP magic."""
    _check_regular(path, file_path)
    _check_magic(file_path)


def _ns(mapping, key):
    value = (mapping or {}).get(key, 0)
    return int(value)


def _from_metadata(path, meta_path):
    try:
        with open(meta_path, encoding='utf-8') as f:
            doc = yaml.safe_load(f)
        info = doc['rosbag2_bagfile_information']
        storage = info.get('storage_identifier', '')
        if storage != 'mcap':
            raise _error(path, f"storage '{storage}' is not supported (only 'mcap')")
        rel = list(info.get('relative_file_paths') or [])
        topics = {}
        for entry in info.get('topics_with_message_count') or []:
            tm = entry['topic_metadata']
            qos = tm.get('offered_qos_profiles', '')
            topics[tm['name']] = TopicInfo(
                name=tm['name'], type=tm['type'],
                serialization_format=tm.get('serialization_format', 'cdr'),
                offered_qos_profiles=qos if isinstance(qos, (str, list)) else '',
                type_description_hash=tm.get('type_description_hash', '') or '',
                message_count=int(entry.get('message_count', 0)))
        bag = Bag(
            path=path, files=[os.path.join(path, r) for r in rel], relative_file_paths=rel,
            storage_identifier=storage, ros_distro=str(info.get('ros_distro', '') or ''),
            starting_time_ns=_ns(info.get('starting_time'), 'nanoseconds_since_epoch'),
            duration_ns=_ns(info.get('duration'), 'nanoseconds'),
            message_count=int(info.get('message_count', 0)), topics=topics,
            custom_data=dict(info.get('custom_data') or {}), version=int(info.get('version', 0)))
    except UnicodeDecodeError as exc:
        raise _error(path, f'metadata.yaml is not text (byte {exc.object[exc.start]:#04x} at '
                           f'offset {exc.start} is not UTF-8)') from None
    except ValueError:
        raise
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError) as exc:
        raise _error(path, f'unreadable metadata.yaml ({type(exc).__name__}: {exc})') from None
    for file_path in bag.files:
        if not os.path.lexists(file_path):
            raise _error(path, f"file '{os.path.basename(file_path)}' named in metadata.yaml "
                               'is missing')
        _check_regular(path, file_path)
    held = sum(_describe_mcap(file_path)['count'] for file_path in bag.files)
    if held < bag.message_count:  # a file cut short after its recorder closed it
        bag.truncated = True
        bag.truncation = (f'its files hold {held} of the {bag.message_count} messages '
                          'metadata.yaml lists')
    return bag


def _from_mcap_files(path, files):
    """Describe .mcap files from their summaries (or by reading them through)."""
    topics, start, end, count, distro, truncated = {}, None, None, 0, '', False
    for file_path in files:
        desc = _describe_mcap(file_path)
        truncated = truncated or desc['truncated']
        for name, (type_name, encoding, qos, type_hash, n) in desc['topics'].items():
            topic = topics.get(name)
            if topic is None:
                topic = topics[name] = TopicInfo(name, type_name, encoding, qos, type_hash, 0)
            topic.message_count += n
        if desc['count']:
            start = desc['start'] if start is None else min(start, desc['start'])
            end = desc['end'] if end is None else max(end, desc['end'])
        count += desc['count']
        distro = distro or desc['distro']
    base = path if os.path.isdir(path) else os.path.dirname(path)
    rel = [os.path.relpath(f, base) if os.path.isdir(path) else os.path.basename(f)
           for f in files]
    return Bag(path=path, files=list(files), relative_file_paths=rel, storage_identifier='mcap',
               ros_distro=distro, starting_time_ns=start or 0,
               duration_ns=(end - start) if start is not None else 0, message_count=count,
               topics=topics, truncated=truncated,
               truncation='a file ends in a torn record (its recorder was stopped before '
                          'closing it)' if truncated else '')


def _distro_from_metadata_record(data):
    text = (data or {}).get('serialized_metadata')
    if not text:
        return ''
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError:
        return ''
    if isinstance(doc, dict):
        doc = doc.get('rosbag2_bagfile_information', doc)
        return str(doc.get('ros_distro', '') or '')
    return ''


def _describe_mcap(file_path):
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    _check_magic(file_path)
    try:
        with open(file_path, 'rb') as f:
            reader = make_reader(f)
            summary_ = reader.get_summary()
            if summary_ is not None and summary_.statistics is not None:
                stats = summary_.statistics
                topics = {}
                for cid, channel in summary_.channels.items():
                    schema = summary_.schemas.get(channel.schema_id)
                    topics[channel.topic] = (
                        schema.name if schema else '', channel.message_encoding,
                        channel.metadata.get('offered_qos_profiles', ''),
                        channel.metadata.get('topic_type_hash', ''),
                        stats.channel_message_counts.get(cid, 0))
                distro = ''
                try:
                    for record in reader.iter_metadata():
                        if record.name == 'rosbag2':
                            distro = _distro_from_metadata_record(record.metadata)
                except (McapError, EOFError, ValueError, KeyError):
                    pass
                return {'topics': topics, 'count': stats.message_count,
                        'start': stats.message_start_time, 'end': stats.message_end_time,
                        'distro': distro, 'truncated': False}
    except OSError as exc:
        raise _error(file_path, f'cannot read ({exc.strerror})') from None
    except (McapError, EOFError, ValueError, KeyError) as exc:
        if not _is_torn(exc):
            raise _unreadable(file_path, exc) from None
    # No summary (a killed recorder): read it through.
    topics, start, end, count = {}, None, None, 0
    for channel, schema, message in _read_through(file_path):
        entry = topics.get(channel.topic)
        if entry is None:
            entry = [schema.name if schema else '', channel.message_encoding,
                     channel.metadata.get('offered_qos_profiles', ''),
                     channel.metadata.get('topic_type_hash', ''), 0]
            topics[channel.topic] = entry
        entry[4] += 1
        count += 1
        t = message.log_time
        start = t if start is None else min(start, t)
        end = t if end is None else max(end, t)
    return {'topics': {k: tuple(v) for k, v in topics.items()}, 'count': count,
            'start': start or 0, 'end': end or 0, 'distro': '', 'truncated': True}


def _unreadable(file_path, exc):
    """The error for an MCAP file the mcap reader gave up on, saying what is wrong in words."""
    if isinstance(exc, KeyError):  # the reader met an id no record of the file defines
        what = f'a record refers to id {exc.args[0]!r}, which no record defines'
    else:
        what = str(exc) or type(exc).__name__
    return _error(file_path, f'not a readable MCAP file: corrupt data ({what})')


def _is_torn(exc):
    return exc.__class__.__name__ in ('EndOfFile', 'InvalidMagic', 'RecordLengthLimitExceeded')


MAGIC = b'\x89MCAP0\r\n'


def _check_magic(file_path):
    try:
        with open(file_path, 'rb') as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        raise _error(file_path, f'cannot read ({exc.strerror})') from None
    if head != MAGIC:
        raise _error(file_path, 'not an MCAP file (bad magic)' if head else 'empty file')


def _read_through(file_path):
    """(channel, schema, message) of every complete record of a file without index; a torn
    end (a killed recorder) ends it quietly."""
    from mcap.reader import NonSeekingReader

    _check_magic(file_path)
    with open(file_path, 'rb') as f:
        reader = NonSeekingReader(f, validate_crcs=False)
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                yield channel, schema, message
        except Exception:  # noqa: BLE001 - a torn last record ends the readable part
            return


def _file_messages(file_path, wanted, start_time_ns, file_index):
    """Sortable tuples ``(log_time, file_index, seq, (topic, type, log_time, data))``."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    _check_magic(file_path)
    try:
        f = open(file_path, 'rb')
    except OSError as exc:
        raise _error(file_path, f'cannot read ({exc.strerror})') from None
    with f:
        try:
            reader = make_reader(f)
            indexed = reader.get_summary() is not None
        except (McapError, EOFError, ValueError, KeyError) as exc:
            if not _is_torn(exc):
                raise _unreadable(file_path, exc) from None
            indexed = False
        if indexed:
            try:
                seq = 0
                for schema, channel, message in reader.iter_messages(
                        topics=None if wanted is None else sorted(wanted),
                        start_time=start_time_ns, log_time_order=True):
                    yield (message.log_time, file_index, seq,
                           (channel.topic, schema.name if schema else '', message.log_time,
                            message.data))
                    seq += 1
                return
            except (McapError, EOFError, ValueError, KeyError) as exc:
                raise _unreadable(file_path, exc) from None
    # Without index: read what is complete, then sort by log time (stable).
    items = []
    for channel, schema, message in _read_through(file_path):
        if wanted is not None and channel.topic not in wanted:
            continue
        if start_time_ns is not None and message.log_time < start_time_ns:
            continue
        items.append((message.log_time, file_index, len(items),
                      (channel.topic, schema.name if schema else '', message.log_time,
                       message.data)))
    items.sort(key=lambda item: (item[0], item[2]))
    yield from items


# ---- `ros2 bag info` ----------------------------------------------------------------------

INDENT = 19  # "Topic information: "


def format_file_size(size):
    """'12.3 KiB' as rosbag2 prints a size (bytes without decimals, else one)."""
    units = ('B', 'KiB', 'MiB', 'GiB', 'TiB')
    value, index = float(size), 0
    while value >= 1024 and index < 4:
        value /= 1024
        index += 1
    return f'{value:.{0 if index == 0 else 1}f} {units[index]}'


def _seconds_ms(ns):
    """(whole seconds, milliseconds) of a time in ns, truncated as std::chrono does."""
    ms = int(ns) // 1_000_000 if ns >= 0 else -((-int(ns)) // 1_000_000)
    return int(ms / 1000), abs(ms) % 1000


def format_duration(ns):
    """'1.234' (seconds, to the millisecond) as rosbag2 prints a duration."""
    sec, ms = _seconds_ms(ns)
    return f'{sec}.{ms:03d}'


def format_time_point(ns):
    """'Dec 14 2026 21:07:29.123 (1765746449.123)': local date and time, then epoch seconds."""
    sec, ms = _seconds_ms(ns)
    local = time.localtime(sec)
    day = f'{local.tm_mday:2d}'
    date = time.strftime('%b ', local) + day + time.strftime(' %Y', local)
    return f"{date} {time.strftime('%H:%M:%S', local)}.{ms:03d} ({sec}.{ms:03d})"


SERVICE_EVENT_SUFFIX = '/_service_event'


def is_service_event_topic(name: str, type_name: str) -> bool:
    """A recorded service's event topic (``/SERVICE/_service_event`` of ``pkg/srv/Name_Event``),
    as rosbag2 tells them apart from topics."""
    return (len(name) > len(SERVICE_EVENT_SUFFIX) and name.endswith(SERVICE_EVENT_SUFFIX)
            and '/srv/' in type_name and type_name.endswith('_Event')
            and len(type_name) > len('_Event'))


def summary(bag):
    """The text ``ros2 bag info BAG`` prints (rosbag2 Jazzy, 0.26): topics in the bag's order,
    recorded services (their event topics) counted and listed apart, and their events left
    out of ``Messages``."""
    pad = ' ' * INDENT
    topics, services = [], []
    for t in bag.topics.values():
        (services if is_service_event_topic(t.name, t.type) else topics).append(t)
    lines = ['']
    files = bag.relative_file_paths or ['']
    lines.append('Files:             ' + files[0])
    lines.extend(pad + f for f in files[1:])
    lines.append('Bag size:          ' + format_file_size(bag.bag_size))
    lines.append('Storage id:        ' + bag.storage_identifier)
    lines.append('ROS Distro:        ' + (bag.ros_distro or 'unknown'))
    lines.append('Duration:          ' + format_duration(bag.duration_ns) + 's')
    lines.append('Start:             ' + format_time_point(bag.starting_time_ns))
    lines.append('End:               ' + format_time_point(bag.end_time_ns))
    lines.append('Messages:          '
                 + str(bag.message_count - sum(t.message_count for t in services)))
    topic_lines = [f'Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | '
                   f'Serialization Format: {t.serialization_format}' for t in topics]
    lines.append('Topic information: ' + (topic_lines[0] if topic_lines else ''))
    lines.extend(pad + line for line in topic_lines[1:])
    lines.append(f'Service:           {len(services)}')
    service_lines = [f'Service: {t.name[:-len(SERVICE_EVENT_SUFFIX)]} | Type: '
                     f'{t.type[:-len("_Event")]} | Event Count: {t.message_count} | '
                     f'Serialization Format: {t.serialization_format}' for t in services]
    lines.append('Service information: ' + (service_lines[0] if service_lines else ''))
    lines.extend(' ' * (INDENT + 2) + line for line in service_lines[1:])
    # rosbag2 ends a service line with a newline, and nothing after an empty list
    return '\n'.join(lines) + ('\n' if service_lines else '')
