"""Files written whole or not at all.

The tuner's result and checkpoint are replaced while a run goes on; a kill, a full disk or a
name the file system refuses must leave the earlier file as it was and no partial one beside
it. The temporary file has a short name of its own (not ``<name>.tmp``, which can be too long
where ``<name>`` is not) in the same folder, so the final rename is atomic.
"""

import contextlib
import os
import tempfile

__all__ = ['WriteFailed', 'atomic_write']


class WriteFailed(Exception):
    """A file could not be written (full disk, no permission...); the message names it. No
    partial file is left, and the file as it was before stays."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_FILE_MODE = 0o666 & ~_umask()  # what open() would give: mkstemp makes files 0600


@contextlib.contextmanager
def atomic_write(path: str, encoding: str = 'utf-8'):
    """``with atomic_write(path) as f: f.write(...)``: ``path`` is replaced by what was written
    once the block ends, or, if writing fails, is left as it was (``WriteFailed``)."""
    folder = os.path.dirname(os.path.abspath(path))
    try:
        descriptor, temporary = tempfile.mkstemp(dir=folder, prefix='.qc-', suffix='.tmp')
    except OSError as exc:
        raise WriteFailed(f'cannot write {path!r}: {exc.strerror or exc}') from None
    try:
        os.fchmod(descriptor, _FILE_MODE)
        with os.fdopen(descriptor, 'w', encoding=encoding) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except OSError as exc:
        _remove(temporary)
        raise WriteFailed(f'cannot write {path!r}: {exc.strerror or exc}') from None
    except BaseException:
        _remove(temporary)
        raise


def _remove(path):
    with contextlib.suppress(OSError):
        os.remove(path)
