"""Signal handling shared by the run loop and the sinks (no ROS, no I/O)."""
from __future__ import annotations

import contextlib
import threading
from typing import Any, Iterator


class RunTerminated(BaseException):
    """Raised by the CLI's and the rig's SIGTERM handler so that every ``finally`` closes its sink."""


@contextlib.contextmanager
def hold_signals() -> Iterator[None]:
    """Hold back SIGINT and SIGTERM for the duration, then deliver them (main thread only).

    The run loop hands each step to every sink inside it, and each sink writes inside it, so
    that the CSV, the recording and the live topics hold a step completely or not at all; the
    interrupt then ends the run between two steps. Nested use is fine."""
    global _DEPTH
    import signal

    if _DEPTH or threading.current_thread() is not threading.main_thread():
        # held already (nested: the outer hold delivers them when it ends), or not the main
        # thread (where signal handlers cannot be set)
        yield
        return
    _DEPTH += 1
    try:
        yield from _hold(signal)
    finally:
        _DEPTH -= 1


_DEPTH = 0  # holds in effect in the main thread (only the outermost sets handlers)


def _hold(signal) -> Iterator[None]:
    pending: list[int] = []
    previous: dict[int, Any] = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[signum] = signal.signal(signum, lambda n, f: pending.append(n))
        except (ValueError, OSError):
            pass
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
        for signum in dict.fromkeys(pending):
            signal.raise_signal(signum)


