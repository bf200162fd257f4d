"""Running `ballistic-sim` in the test process, and the one-line error contract."""
from __future__ import annotations

from ballistic_sim.cli import main


def run_main(argv, capsys) -> tuple[int, str, str]:
    """``main(argv)`` as the console script runs it: argparse's SystemExit becomes the exit status."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as e:
        rc = e.code if isinstance(e.code, int) else 1
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc, err, *fragments):
    """Exit status 2, no traceback, exactly one line on stderr that holds every fragment."""
    assert rc == 2, err
    assert "Traceback" not in err
    assert err.endswith("\n") and err.count("\n") == 1, f"expected one line on stderr, got:\n{err}"
    for fragment in fragments:
        assert fragment in err, (fragment, err)
