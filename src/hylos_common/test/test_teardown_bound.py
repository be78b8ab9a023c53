"""The bound on a process's teardown (hylos_common.node._TeardownBound, docs/safety.md
Signals): it ends a process stuck in a C call that holds the GIL, with the exit code it
was given and the threads' stacks on stderr, and a cancelled bound ends nothing."""

import subprocess
import sys
import time

import pytest

STUCK = """
import ctypes, sys
from hylos_common.node import _TeardownBound
bound = _TeardownBound(0.5, {code})
print('armed', flush=True)
ctypes.PyDLL(None).sleep({sleep})   # a C call that keeps the GIL, as rclpy's do
{after}
sys.exit(9)
"""


def _run(code: int, sleep: int, after: str = '') -> tuple[subprocess.CompletedProcess, float]:
    source = STUCK.format(code=code, sleep=sleep, after=after)
    wall = time.monotonic()
    result = subprocess.run([sys.executable, '-c', source], capture_output=True, text=True,
                            timeout=30)
    return result, time.monotonic() - wall


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='POSIX timers of glibc')
@pytest.mark.parametrize('code', [0, 1])
def test_a_teardown_stuck_with_the_gil_ends_with_its_exit_code_and_the_stacks(code):
    result, wall = _run(code, sleep=20)
    assert result.returncode == code, result.stderr
    assert wall < 10.0, wall                       # not the 20 s of the stuck call
    assert 'armed' in result.stdout
    assert 'most recent call first' in result.stderr and 'Traceback' not in result.stderr


def test_a_cancelled_bound_ends_nothing():
    result, _ = _run(0, sleep=0, after='bound.cancel(); import time; time.sleep(1.0)')
    assert result.returncode == 9, result.stderr
    assert 'most recent call first' not in result.stderr
