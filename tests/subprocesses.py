"""Helpers for tests that drive a real subprocess (imported by the tests, not run as a script)."""
import os
import signal
import time


def kill_after_progress(proc, prefix: str, count: int, timeout_s: float) -> int:
    """Read ``proc``'s stdout until a line ``<prefix> <n>`` with ``n >= count`` (or ``timeout_s``),
    then SIGKILL it. Returns the last ``n`` seen (-1 if none). The process is always reaped."""
    last = -1
    try:
        deadline = time.monotonic() + timeout_s
        while last < count and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith(prefix):
                last = int(line.split()[1])
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)
    return last
