"""``reindex``: repair a bag whose recorder was stopped before it closed it, like ``ros2 bag
reindex``.

    ros2 run qc_bag reindex recordings/run1
    ros2 bag reindex recordings/run1 -s mcap

A recorder that is killed (SIGKILL, a crash; the plant's ``record_bag`` or ``ros2 run qc_bag
record``) leaves a bag folder without ``metadata.yaml`` whose ``.mcap`` file has no summary, no
index and no footer, and may end in a torn record: qc_bag's own reader and mcap's stream reader
read it, rosbags and mcap's indexed reader do not. ``reindex BAG``

1. takes the bag's files as rosbag2's reindexer does: the ``NAME_N.mcap`` files of the folder,
   in the order of N;
2. leaves a complete file (closing magic, footer, summary with statistics) as it is, and
   rewrites any other from its complete records: the same schemas, channels, messages (bytes,
   log and publish times, sequence numbers), attachments and metadata records, written with
   the mcap library's Writer as ``bag_writer`` writes (chunked, in the file's own compression),
   then summary, indexes and footer. A torn last record, which no reader can use, is dropped.
   The new file is written next to the old one, synced to disk, and renamed over it;
3. writes ``metadata.yaml`` (version 9, as rosbag2 and ``bag_writer`` write it) from the files:
   message counts, times, and the topics with the offered QoS and type hash their channels
   hold; ``custom_data`` and ``ros_distro`` come from the old metadata.yaml and the files'
   ``rosbag2`` records, where they are still there (a killed recorder wrote neither; then
   ``ros_distro`` is the one qc_bag's writer writes, for a file it wrote).

Nothing is changed unless every file can be read: a path that is not a bag folder, a FIFO or a
device, a file that is not MCAP or is corrupt (not merely cut short), or a file that a running
process (a recorder still recording) holds open for writing is refused before anything is
written, with one line on stderr and exit status 2. A failure while writing (a full disk)
leaves each file as it was (or, if it was replaced before, as its complete copy), with one line
and exit status 1. What was done is printed on stdout: per file, the messages kept and the bytes
of a torn record dropped, then what metadata.yaml lists.
"""

from contextlib import suppress
from dataclasses import dataclass, field
import os
import re
import stat
import sys
import tempfile

from qc_common.startup import ArgumentParser, BadInput, check_output, entry_point

__all__ = ['main', 'reindex']

PROG = 'reindex'
FILE_NAME = re.compile(r'^.+_(\d+)\.mcap$')
"""A bag's storage file, as rosbag2's reindexer finds them (``NAME_N.EXT``), for storage mcap."""
ALLOWED = 'reindex takes a bag folder holding NAME_N.mcap files'
CHUNK_SIZE = 768 * 1024  # as bag_writer writes
COMPRESSIONS = ('', 'zstd', 'lz4')
MAGIC = b'\x89MCAP0\r\n'
EXIT_FAILED = 1
WRITER_LIBRARY = 'qc_bag.bag_writer'
"""How qc_bag's writer names itself in an MCAP header."""
LIBRARY = 'qc_bag.reindex (mcap python)'
"""The header's library of a file whose own header was torn."""


def build_parser(prog=PROG):
    parser = ArgumentParser(
        prog=prog, description='Reconstruct the metadata file of a bag, and repair its .mcap '
                               'files if their recorder was stopped before closing them')
    parser.add_argument('bag_path', help='Bag to open (the bag folder)')
    parser.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                        help="Storage implementation of bag (only 'mcap').")
    return parser


class _Corrupt(Exception):
    """A record of an MCAP file is complete but cannot be read (message: where and why)."""


@dataclass
class FileScan:
    """What one ``.mcap`` file of the bag holds, read before anything is written."""

    path: str
    size: int
    complete: bool = False   # closing magic, footer and a summary with statistics: kept as is
    footer: bool = False     # its footer record was read
    kept: int = 0            # bytes up to the end of its last complete record
    profile: str = 'ros2'
    library: str = ''
    compression: str = 'zstd'
    schemas: dict = field(default_factory=dict)    # id -> mcap Schema
    channels: dict = field(default_factory=dict)   # id -> mcap Channel, in the file's order
    counts: dict = field(default_factory=dict)     # channel id -> messages
    count: int = 0
    start: int = None        # first and last log time [ns], None without messages
    end: int = None
    rosbag2: dict = field(default_factory=dict)    # its 'rosbag2' record's metadata, if any

    @property
    def name(self):
        return os.path.basename(self.path)

    @property
    def dropped(self):
        """Bytes after its last complete record."""
        return self.size - self.kept

    def add_message(self, channel_id, log_time):
        self.counts[channel_id] = self.counts.get(channel_id, 0) + 1
        self.count += 1
        self.start = log_time if self.start is None else min(self.start, log_time)
        self.end = log_time if self.end is None else max(self.end, log_time)


def _records(f, size):
    """``(record, end offset)`` of each complete record of the MCAP stream ``f`` of ``size``
    bytes, from its header to its footer or to where a torn record (one that runs past the end
    of the file) starts; a chunk is yielded, then each record it holds (with its end). After
    the footer, the closing magic is ``(None, end offset)``.

    Raises _Corrupt for a record that is complete but unreadable (bad CRC, bad compression,
    bad fields): data a stopped recorder cannot leave.
    """
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader, breakup_chunk

    records = StreamReader(f, emit_chunks=True).records
    begin = len(MAGIC)
    while True:
        try:
            record = next(records)
        except StopIteration:  # the footer and the closing magic
            yield None, f.tell()
            return
        except Exception as exc:  # noqa: BLE001 - any reader error; where it is tells
            if f.tell() >= size:  # the record runs past the end: torn
                return
            raise _Corrupt(f'in the record at byte {begin} ({_what(exc)})') from None
        end = f.tell()
        yield record, end
        if isinstance(record, Chunk):
            if record.compression not in COMPRESSIONS:
                raise _Corrupt(f'in the chunk at byte {begin} (compression '
                               f'{record.compression!r}; MCAP chunks are {COMPRESSIONS})')
            try:
                inner = breakup_chunk(record, validate_crc=True)
            except Exception as exc:  # noqa: BLE001 - any decoding error of a whole chunk
                raise _Corrupt(f'in the chunk at byte {begin} ({_what(exc)})') from None
            for item in inner:
                yield item, end
        begin = end


def _what(exc):
    return (str(exc) or type(exc).__name__).splitlines()[0]


def _rosbag2_record(metadata):
    """custom_data and ros_distro of a file's ``rosbag2`` metadata record, as rosbag2 reads
    them ({} if unreadable)."""
    import yaml

    out = {}
    try:
        doc = yaml.safe_load(metadata.get('serialized_metadata') or '') or {}
    except yaml.YAMLError:
        doc = {}
    if isinstance(doc, dict):
        doc = doc.get('rosbag2_bagfile_information', doc)
        if isinstance(doc.get('custom_data'), dict):
            out['custom_data'] = doc['custom_data']
        if doc.get('ros_distro'):
            out['ros_distro'] = str(doc['ros_distro'])
    if metadata.get('ROS_DISTRO'):  # older rosbag2 versions
        out.setdefault('ros_distro', str(metadata['ROS_DISTRO']))
    return out


def _scan_complete(scan):
    """Fill ``scan`` from the file's summary if it is a complete, indexed MCAP file; False if
    it is not (then it is read through)."""
    from mcap.reader import make_reader

    try:
        with open(scan.path, 'rb') as f:
            if scan.size < 2 * len(MAGIC):
                return False
            f.seek(-len(MAGIC), os.SEEK_END)
            if f.read(len(MAGIC)) != MAGIC:
                return False
            f.seek(0)
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return False
            header = reader.get_header()
            records = [m for m in reader.iter_metadata() if m.name == 'rosbag2']
    except Exception:  # noqa: BLE001 - no readable summary: read the file through instead
        return False
    stats = summary.statistics
    scan.complete = scan.footer = True
    scan.kept = scan.size
    scan.profile, scan.library = header.profile, header.library
    if summary.chunk_indexes:
        scan.compression = summary.chunk_indexes[0].compression
    scan.schemas = dict(summary.schemas)
    scan.channels = dict(sorted(summary.channels.items()))
    scan.counts = dict(stats.channel_message_counts)
    scan.count = stats.message_count
    if stats.message_count:
        scan.start, scan.end = stats.message_start_time, stats.message_end_time
    if records:
        scan.rosbag2 = _rosbag2_record(records[-1].metadata)
    return True


def _scan_stream(scan):
    """Fill ``scan`` by reading the file's complete records (raises _Corrupt)."""
    from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema

    with open(scan.path, 'rb') as f:
        chunked = False
        for record, end in _records(f, scan.size):
            scan.kept = end
            if isinstance(record, Header):
                scan.profile, scan.library = record.profile, record.library
            elif isinstance(record, Chunk):
                if not chunked:
                    scan.compression, chunked = record.compression, True
            elif isinstance(record, Schema):
                scan.schemas.setdefault(record.id, record)
            elif isinstance(record, Channel):
                if record.schema_id and record.schema_id not in scan.schemas:
                    raise _Corrupt(f'before byte {end} (channel {record.topic} refers to schema '
                                   f'{record.schema_id}, which no record before defines)')
                scan.channels.setdefault(record.id, record)
            elif isinstance(record, Message):
                if record.channel_id not in scan.channels:
                    raise _Corrupt(f'before byte {end} (a message refers to channel '
                                   f'{record.channel_id}, which no record before defines)')
                scan.add_message(record.channel_id, record.log_time)
            elif isinstance(record, Metadata) and record.name == 'rosbag2':
                scan.rosbag2 = _rosbag2_record(record.metadata)
            elif isinstance(record, Footer):
                scan.footer = True


def _writers(file_path):
    """PIDs of the other processes (whose /proc this one may read) that hold ``file_path``
    open for writing: a recorder still recording ([] where there is no /proc)."""
    target = os.path.realpath(file_path)
    try:
        pids = [int(p) for p in os.listdir('/proc') if p.isdigit()]
    except OSError:
        return []
    found = []
    for pid in pids:
        if pid == os.getpid():
            continue
        fd_dir = f'/proc/{pid}/fd'
        try:
            fds = os.listdir(fd_dir)
        except OSError:
            continue
        for fd in fds:
            try:
                if os.readlink(f'{fd_dir}/{fd}') != target:
                    continue
                with open(f'/proc/{pid}/fdinfo/{fd}', encoding='ascii') as info:
                    flags = next((int(line.split()[1], 8) for line in info
                                  if line.startswith('flags:')), 0)
            except (OSError, ValueError, IndexError):
                continue
            if (flags & os.O_ACCMODE) in (os.O_WRONLY, os.O_RDWR):
                found.append(pid)
                break
    return found


def _refuse(path, what):
    return BadInput(f"bag '{path}': {what}; {ALLOWED}")


def _bag_files(folder):
    """The folder's NAME_N.mcap files in the order of N, each checked (BadInput if one is not
    a regular MCAP file, or is open for writing), and the names of other .mcap files there."""
    from qc_bag.bag_reader import check_mcap_file

    if not os.path.lexists(folder):
        raise _refuse(folder, 'does not exist')
    if not os.path.isdir(folder):
        what = 'a file' if os.path.isfile(folder) else 'a FIFO, a device or a broken link'
        raise _refuse(folder, f'is {what}, not a folder')
    try:
        names = sorted(os.listdir(folder))
    except OSError as exc:
        raise _refuse(folder, f'cannot be listed ({exc.strerror})') from None
    numbered = sorted((int(m.group(1)), name) for name in names
                      if (m := FILE_NAME.match(name)))
    if not numbered:
        shown = ', '.join(names[:5]) + (', ...' if len(names) > 5 else '')
        raise _refuse(folder, 'no NAME_N.mcap file in the folder (it holds '
                              + (shown or 'nothing') + ')')
    files = [os.path.join(folder, name) for _, name in numbered]
    for path in files:
        try:
            check_mcap_file(folder, path)
        except ValueError as exc:
            raise BadInput(f'{exc}; {ALLOWED}') from None
    meta = os.path.join(folder, 'metadata.yaml')
    if os.path.lexists(meta) and not os.path.isfile(meta):
        raise _refuse(folder, 'its metadata.yaml is not a regular file (a folder, a FIFO or a '
                              'device is never replaced)')
    for path in files:
        pids = _writers(path)
        if pids:
            raise BadInput(f"bag '{folder}': '{os.path.basename(path)}' is open for writing "
                           f"by process {', '.join(map(str, pids))} (a recorder still "
                           'recording?): stop it (Ctrl-C closes its bag), then reindex')
    taken = {name for _, name in numbered}
    return files, [name for name in names if name.endswith('.mcap') and name not in taken]


def _old_metadata(folder):
    """The old metadata.yaml's ``rosbag2_bagfile_information`` ({} if none or unreadable)."""
    import yaml

    try:
        with open(os.path.join(folder, 'metadata.yaml'), encoding='utf-8') as f:
            doc = yaml.safe_load(f)
        info = doc['rosbag2_bagfile_information']
        return info if isinstance(info, dict) else {}
    except (OSError, ValueError, yaml.YAMLError, KeyError, TypeError):
        return {}


def _bag_info(scans, old):
    """The new metadata.yaml mapping (``bag_writer.bag_metadata``) of the scanned files, with
    what only the old metadata.yaml still knows."""
    from qc_bag.bag_writer import ROS_DISTRO, bag_metadata

    old_topics = {}
    for entry in old.get('topics_with_message_count') or []:
        with suppress(KeyError, TypeError):
            old_topics[entry['topic_metadata']['name']] = entry['topic_metadata']
    topics = {}
    for scan in scans:
        for cid, channel in scan.channels.items():
            schema = scan.schemas.get(channel.schema_id)
            topic = topics.get(channel.topic)
            if topic is None:
                topic = topics[channel.topic] = {
                    'name': channel.topic, 'type': schema.name if schema else '',
                    'serialization_format': channel.message_encoding,
                    'offered_qos_profiles': '', 'type_description_hash': '',
                    'message_count': 0}
            for key, meta_key in (('offered_qos_profiles', 'offered_qos_profiles'),
                                  ('type_description_hash', 'topic_type_hash')):
                topic[key] = topic[key] or channel.metadata.get(meta_key, '')
            topic['message_count'] += scan.counts.get(cid, 0)
    for name, topic in topics.items():
        known = old_topics.get(name, {})
        for key in ('offered_qos_profiles', 'type_description_hash'):
            if not topic[key] and isinstance(known.get(key), str):
                topic[key] = known[key]
    # rosbag2 takes custom_data and ros_distro from the file that starts last; what the old
    # metadata.yaml holds (perhaps edited since) wins
    custom, distro = {}, ''
    for scan in sorted(scans, key=lambda s: s.start or 0):
        custom.update(scan.rosbag2.get('custom_data') or {})
        distro = scan.rosbag2.get('ros_distro') or distro
    if isinstance(old.get('custom_data'), dict):
        custom.update(old['custom_data'])
    distro = str(old.get('ros_distro') or '') or distro
    if not distro and all(scan.library.startswith(WRITER_LIBRARY) for scan in scans):
        distro = ROS_DISTRO  # what qc_bag's writer would have written on closing
    return bag_metadata(list(topics.values()),
                        [(scan.name, scan.start, scan.end, scan.count) for scan in scans],
                        custom, distro)


def _fsync_folder(folder):
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _copied_records(f, scan):
    """The records ``_scan_stream`` read, read again (OSError if they are not the same)."""
    try:
        yield from _records(f, scan.size)
    except _Corrupt as exc:
        raise OSError(0, f'{scan.name} changed while it was reindexed ({exc}); it is kept as '
                         'it is') from None


def _rewrite(scan, info):
    """Write the complete records of ``scan``'s file, then summary, indexes and footer, into a
    new file next to it; check it, sync it and rename it over the old one."""
    from mcap.reader import make_reader
    from mcap.records import Attachment, Channel, Message, Metadata, Schema
    from mcap.writer import CompressionType, Writer

    from qc_bag.bag_writer import serialized_metadata

    kinds = {'': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
             'lz4': CompressionType.LZ4}
    before = os.stat(scan.path)
    folder = os.path.dirname(scan.path)
    fd, tmp = tempfile.mkstemp(prefix=f'.{scan.name}.', suffix='.reindex', dir=folder)
    try:
        with os.fdopen(fd, 'wb') as out:
            writer = Writer(out, chunk_size=CHUNK_SIZE, compression=kinds[scan.compression])
            writer.start(profile=scan.profile, library=scan.library or LIBRARY)
            schema_ids, channel_ids = {0: 0}, {}
            with open(scan.path, 'rb') as f:
                for record, end in _copied_records(f, scan):
                    if end > scan.kept:
                        break
                    if isinstance(record, Schema) and record.id not in schema_ids:
                        schema_ids[record.id] = writer.register_schema(
                            record.name, record.encoding, record.data)
                    elif isinstance(record, Channel) and record.id not in channel_ids:
                        channel_ids[record.id] = writer.register_channel(
                            record.topic, record.message_encoding,
                            schema_ids[record.schema_id], record.metadata)
                    elif isinstance(record, Message):
                        writer.add_message(channel_ids[record.channel_id], record.log_time,
                                           record.data, record.publish_time, record.sequence)
                    elif isinstance(record, Attachment):
                        writer.add_attachment(record.create_time, record.log_time,
                                              record.name, record.media_type, record.data)
                    elif isinstance(record, Metadata) and record.name != 'rosbag2':
                        writer.add_metadata(record.name, record.metadata)
            writer.add_metadata('rosbag2', serialized_metadata(info))
            writer.finish()
            out.flush()
            os.fsync(out.fileno())
        with open(tmp, 'rb') as f:  # what is renamed over the old file holds every message
            stats = make_reader(f).get_summary().statistics
        if stats.message_count != scan.count:
            raise OSError(0, f'the new file holds {stats.message_count} of the {scan.count} '
                             'messages; the old file is kept')
        now = os.stat(scan.path)
        if (now.st_size, now.st_mtime_ns) != (before.st_size, before.st_mtime_ns) or (
                now.st_size != scan.size):
            raise OSError(0, 'the file changed while it was reindexed (is it being recorded?); '
                             'it is kept as it is')
        os.chmod(tmp, stat.S_IMODE(before.st_mode))
        os.replace(tmp, scan.path)
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_folder(folder)


def reindex(folder, out=sys.stdout):
    """Repair the bag ``folder`` (see the module's description) and print what was done to
    ``out``; returns the new metadata. Raises BadInput for a bag it will not touch, OSError
    for a failure while writing (the files are then as they were)."""
    from qc_bag.bag_reader import format_duration
    from qc_bag.bag_writer import write_metadata_yaml

    files, ignored = _bag_files(folder)
    try:
        check_output(folder, 'bag folder', overwrite=True, directory=True)
    except BadInput as exc:
        raise BadInput(f'{exc}: reindex writes metadata.yaml (and repaired files) there') \
            from None
    scans = []
    for path in files:
        scan = FileScan(path=path, size=os.path.getsize(path))
        if not _scan_complete(scan):
            try:
                _scan_stream(scan)
            except _Corrupt as exc:
                raise BadInput(f"bag '{path}': not a readable MCAP file: corrupt data {exc} "
                               '(a stopped recorder leaves only a torn end); nothing was '
                               'changed') from None
        scans.append(scan)
    old = _old_metadata(folder)
    info = _bag_info(scans, old)
    if ignored:  # as rosbag2's reindexer: they are not the bag's (not NAME_N.mcap)
        print(f"{PROG}: left out (not named NAME_N.mcap): {', '.join(ignored)}", file=out)
    for scan in scans:
        topics = len({c.topic for c in scan.channels.values()})
        held = f'{scan.count} messages on {topics} topics'
        if scan.complete:
            print(f'{PROG}: {scan.name}: complete ({held}), left as it is', file=out)
            continue
        _rewrite(scan, info)
        dropped = (f'{scan.dropped} bytes of a torn last record dropped' if scan.dropped
                   else 'no torn record')
        why = ('' if scan.footer
               else ' (no footer: its recorder was stopped before closing it)')
        print(f'{PROG}: {scan.name}: {held} kept, {dropped}{why}; rewritten with summary, '
              'index and footer', file=out)
    write_metadata_yaml(folder, info, fsync=True)
    _fsync_folder(folder)
    print(f"{PROG}: wrote {os.path.join(folder, 'metadata.yaml')}: {info['message_count']} "
          f"messages, {len(info['topics_with_message_count'])} topics, "
          f"{format_duration(info['duration']['nanoseconds'])} s", file=out)
    return info


@entry_point(PROG)
def main(argv=None):
    """Entry point of ``ros2 run qc_bag reindex``; returns the exit status."""
    args = build_parser().parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        reindex(args.bag_path)
    except OSError as exc:
        print(f"{PROG}: error: bag '{args.bag_path}': {exc.filename or 'reindexing'}: "
              f'{exc.strerror or exc} (nothing is lost: a file is replaced only by a complete '
              'copy on disk)', file=sys.stderr)
        return EXIT_FAILED
    return 0


if __name__ == '__main__':
    sys.exit(main())
