"""ROS-free pieces of the start-up and write paths: SIGINT held while a program starts
(``qc_common.interrupts``) and files replaced whole or not at all (``qc_common.atomic_file``).
The executables that use them are tested as a user runs them in ``test_hostile_sweep.py``."""

import os
import subprocess
import sys
import textwrap

import pytest

from qc_common.atomic_file import WriteFailed, atomic_write


def run_python(code):
    return subprocess.run([sys.executable, '-c', textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=60)


def test_a_held_ctrl_c_waits_for_release_and_then_interrupts():
    proc = run_python('''
        import os, signal
        from qc_common import interrupts
        interrupts.hold()
        os.kill(os.getpid(), signal.SIGINT)
        print('still running, pending', interrupts.pending(), flush=True)
        try:
            interrupts.release()
        except KeyboardInterrupt:
            print('interrupted at release', flush=True)
        try:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(10 ** 7):
                pass
        except KeyboardInterrupt:
            print('live again', flush=True)
    ''')
    assert proc.stdout.splitlines() == ['still running, pending True',
                                        'interrupted at release', 'live again'], proc.stderr


def test_a_ctrl_c_during_the_import_of_an_entry_module_ends_it_quietly(tmp_path):
    (tmp_path / 'slow_module.py').write_text(textwrap.dedent('''
        import os, signal
        os.kill(os.getpid(), signal.SIGINT)  # as if Ctrl-C came while scipy was imported
        def main(argv=None):
            print('main ran')
            return 0
    '''))
    proc = run_python(f'''
        import sys
        sys.path.insert(0, {str(tmp_path)!r})
        from qc_common.interrupts import lazy_main
        sys.exit(lazy_main('slow_module')())
    ''')
    assert (proc.returncode, proc.stdout, proc.stderr) == (130, '', '')


def test_a_sigint_ignored_at_start_is_taken_as_rclpy_takes_it():
    # a non-interactive shell starts `node &` with SIGINT ignored; `kill -INT` must stop it
    proc = run_python('''
        import os, signal
        from qc_common import interrupts
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        interrupts.hold()
        os.kill(os.getpid(), signal.SIGINT)
        print(interrupts.pending())
    ''')
    assert proc.stdout.strip() == 'True', proc.stderr


def test_a_file_is_replaced_whole(tmp_path):
    path = tmp_path / 'result.yaml'
    path.write_text('old\n')
    with atomic_write(str(path)) as f:
        f.write('new\n')
    assert path.read_text() == 'new\n'
    assert os.listdir(tmp_path) == ['result.yaml']
    assert oct(path.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def test_a_failed_write_leaves_the_old_file_and_nothing_beside_it(tmp_path):
    path = tmp_path / 'checkpoint.json'
    path.write_text('{"old": true}')
    with pytest.raises(WriteFailed, match=r"checkpoint.json'.*No space left on device"):
        with atomic_write(str(path)) as f:
            f.write('{"new": ')
            raise OSError(28, 'No space left on device')
    assert path.read_text() == '{"old": true}'
    assert os.listdir(tmp_path) == ['checkpoint.json']


def test_a_name_of_255_bytes_is_written_though_name_tmp_would_be_too_long(tmp_path):
    path = tmp_path / ('n' * 250 + '.yaml')
    with atomic_write(str(path)) as f:
        f.write('x')
    assert path.read_text() == 'x' and len(os.listdir(tmp_path)) == 1


def test_a_folder_that_cannot_hold_the_file_is_named(tmp_path):
    with pytest.raises(WriteFailed, match='No such file or directory'):
        with atomic_write(str(tmp_path / 'missing' / 'result.yaml')) as f:
            f.write('x')


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask
