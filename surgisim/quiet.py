"""Silence the C and C++ libraries' own printing (PyBullet's banner, urdfdom's parse errors)."""
import contextlib
import os
import sys


@contextlib.contextmanager
def quiet_c_output():
    """Redirect file descriptors 1 and 2 to /dev/null for the duration (Python errors still raise)."""
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        saved = os.dup(1), os.dup(2)
    except OSError:  # no usable file descriptors (e.g. captured streams): print as is
        yield
        return
    with open(os.devnull, "w") as devnull:
        os.dup2(devnull.fileno(), 1)
        os.dup2(devnull.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
