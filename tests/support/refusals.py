"""The check every bad-input test makes of an executable's refusal."""


def assert_one_line_refusal(proc, *names):
    """The refusal's one stderr line, after checking exit code 2, no traceback, and that the
    line names each of ``names``."""
    shown = f'rc {proc.returncode}\nstdout: {proc.stdout[-1500:]}\nstderr: {proc.stderr[-1500:]}'
    assert proc.returncode == 2, shown
    assert 'Traceback' not in proc.stdout + proc.stderr, shown
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, shown
    for name in names:
        assert name in lines[0], shown
    return lines[0]
