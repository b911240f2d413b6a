"""Signal handling shared by the run loop and the sinks (no ROS, no I/O)."""
from __future__ import annotations

import contextlib
import threading
from typing import Any, Iterator


class RunTerminated(BaseException):
    """Raised by the CLI's and the rig's SIGTERM handler so that every ``finally`` closes its sink."""


class ParentProcessEnded(KeyboardInterrupt):
    """What a side process (:mod:`virtual_kc.sinks.side_process`) closes its sinks with when its
    parent ended without closing it (killed, say): they close as interrupted (a KeyboardInterrupt),
    and a recording names this, not a Ctrl-C, as how the run ended."""


def signal_raised_in(exc: BaseException) -> BaseException | None:
    """The KeyboardInterrupt, RunTerminated or SystemExit that ``exc`` hides, if any.

    A signal handler that raises while a compiled (numba) function runs leaves the exception set
    when the function returns its result, and CPython reports that as a SystemError ("returned a
    result with an exception set") caused by it, sometimes twice over. Walks ``__cause__`` and
    ``__context__``."""
    seen = set()
    e = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, (KeyboardInterrupt, RunTerminated, SystemExit)):
            return e
        e = e.__cause__ or e.__context__
    return None


def compiled_call(fn):
    """``fn`` (a call into compiled code) with the interrupt a signal handler raised during it
    re-raised as itself instead of a SystemError: Ctrl-C or SIGTERM during a solve then ends a
    run as it does anywhere else (exit 130 or 143, outputs closed), not as an internal error."""
    import functools

    @functools.wraps(fn)
    def call(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except SystemError as e:
            interrupt = signal_raised_in(e)
            if interrupt is None:
                raise
            raise interrupt.with_traceback(None) from None
    return call


@contextlib.contextmanager
def hold_signals() -> Iterator[None]:
    """Hold back SIGINT and SIGTERM for the duration, then deliver them (main thread only).

    The run loop hands each step to every sink inside it, and each sink writes inside it, so
    that the CSV, the recording and the live topics hold a step completely or not at all; the
    interrupt then ends the run between two steps. Nested use is fine."""
    if _DEPTH or threading.current_thread() is not threading.main_thread():
        # held already (nested: the outer hold delivers them when it ends), or not the main
        # thread (where signal handlers cannot be set)
        yield
        return
    with SignalHold():  # one body: the handlers set, then restored and what came delivered
        yield


_DEPTH = 0  # holds in effect in the main thread (only the outermost sets handlers)


class SignalHold:
    """:func:`hold_signals` for the bodies of a loop, with the handlers set once for the whole
    loop: ``hold_signals`` sets and restores two handlers each time (about 12 us, a run's every
    step), a body here costs two method calls.

    ::

        with SignalHold() as hold:     # the handlers are set here and restored at the end
            while more:
                with hold.body:        # a signal is delivered when the body ends
                    ...

    A signal that comes during a body is delivered when the body ends (the previous handlers
    restored for it, so it acts as it would have: e.g. KeyboardInterrupt); one that comes
    between two bodies, when the next one begins (or when the loop ends). Outside the main
    thread, or inside another hold, it holds nothing itself (the outer hold delivers)."""

    def __init__(self) -> None:
        self._pending: list[int] = []
        self._previous: dict[int, Any] = {}
        self._active = False
        self.body = _HoldBody(self)

    def __enter__(self) -> "SignalHold":
        global _DEPTH
        if _DEPTH or threading.current_thread() is not threading.main_thread():
            return self
        self._install()
        self._active = True
        _DEPTH += 1
        return self

    def __exit__(self, *exc) -> bool:
        global _DEPTH
        if self._active:
            self._active = False
            _DEPTH -= 1
            self._restore()
            self._raise_pending()
        return False

    def _install(self) -> None:
        import signal

        pending = self._pending
        for signum in (signal.SIGINT, signal.SIGTERM):
            try:
                self._previous[signum] = signal.signal(signum, lambda n, f: pending.append(n))
            except (ValueError, OSError):
                pass

    def _restore(self) -> None:
        import signal

        for signum, handler in self._previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
        self._previous.clear()

    def _raise_pending(self) -> None:
        import signal

        pending = list(dict.fromkeys(self._pending))
        self._pending.clear()
        for signum in pending:
            signal.raise_signal(signum)

    def deliver(self) -> None:
        """Deliver what came so far, with the previous handlers (then hold again)."""
        if not (self._pending and self._active):
            return
        self._restore()
        try:
            self._raise_pending()
        finally:
            self._install()


class _HoldBody:
    __slots__ = ("_hold",)

    def __init__(self, hold: SignalHold) -> None:
        self._hold = hold

    def __enter__(self) -> None:
        if self._hold._pending:  # came between two bodies
            self._hold.deliver()

    def __exit__(self, *exc) -> bool:
        if self._hold._pending:
            self._hold.deliver()
        return False
