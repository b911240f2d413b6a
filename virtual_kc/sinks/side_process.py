"""Sinks and render jobs in a child Python process: the run's second CPU core.

A run's critical path is one Python thread: imports, the solve, each sink's ``write``, then the
plots. Two parts of it need nothing from the solver but the step stream: the Rerun recording
(``rerun`` takes about 0.5 s to import) and the PNG rendering (matplotlib: about 0.35 s to import,
then about 0.4 s per figure). A :class:`SideProcess` is a fresh interpreter, started at the
beginning of a run, that imports those while the main process solves, then runs

* sinks (:meth:`SideProcess.sink`): a :class:`RemoteSink` stands for the real sink in the main
  process and forwards ``__enter__`` / ``write(step)`` / ``__exit__`` (the
  :class:`~virtual_kc.kc.stream.StepRecord` is pickled, about 8 kB a step, once per step however
  many sinks of the child write it);
* calls (:meth:`SideProcess.submit`): ``module:function`` with picklable arguments, the result
  sent back (the plots, the geometry PNG);
* a sink's own methods (:meth:`RemoteSink.call`), in order with its writes: the rig's recorder
  (:class:`~virtual_kc.sinks.mcap_sink.ForwardingMcapSink`) is sent the bytes of the messages
  the rig published, not the step.

Used by ``run_sequence(side_processes=True)`` (the ``rig`` and ``virtual-kc run``); a notebook's
``run_sequence()`` keeps everything in its own process.

Failure semantics match the in-process sinks: an exception in the child is raised in the main
process (as :class:`SideProcessError`, with the child's traceback) at the next write, enter, exit
or result. The child ignores SIGINT (Ctrl-C reaches the whole process group; the main process
closes the child's sinks in order, as it does its own), and if the main process dies (SIGKILL),
the child still does everything already in the pipe (the steps written so far), then exits its
open sinks as interrupted (:class:`~virtual_kc.signals.ParentProcessEnded`, a
KeyboardInterrupt: a recording's outcome names it) and exits. The writes of a *lazy* sink (the
Rerun file: ``sink(..., lazy=True)``) wait in the main process, at most
``SideProcess.BATCH_REQUESTS`` requests or ``BATCH_S``, and go with the next request in one
send: a SIGKILL loses those (an error of theirs is raised a few writes later); every other
request, and so every other sink's write, goes at once with the lazy ones before it.

Protocol: length-prefixed pickles; requests on the child's stdin, replies on a private copy of
its stdout (its file descriptor 1 then points at stderr, so that a stray print cannot corrupt it).
"""
from __future__ import annotations

import collections
import contextlib
import importlib
import os
import pickle
import select
import struct
import subprocess
import sys
import time
import traceback

_HEADER = struct.Struct("<Q")


class SideProcessError(RuntimeError):
    """An exception raised in a side process (its type, message and traceback are in the text)."""


def _send(f, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:  # a raw (unbuffered) pipe write may take only part of it
        view = view[f.write(view):]
    f.flush()


#: Requested size of the pipe to the child (Linux F_SETPIPE_SZ; the default is 64 kB, the limit
#: for a normal user /proc/sys/fs/pipe-max-size, 1 MB by default).
PIPE_BYTES = 1 << 20


def _grow_pipe(f) -> None:
    try:
        import fcntl

        fcntl.fcntl(f.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), PIPE_BYTES)
    except (ImportError, OSError, ValueError):
        pass  # another OS, or a lower limit: writes then wait for the child sooner


def _read_exact(f, n: int) -> bytes | None:
    chunks = []
    while n:
        b = f.read(n)
        if not b:
            return None
        chunks.append(b)
        n -= len(b)
    return b"".join(chunks)


def _recv(f):
    head = _read_exact(f, _HEADER.size)
    if head is None:
        raise EOFError
    body = _read_exact(f, _HEADER.unpack(head)[0])
    if body is None:
        raise EOFError
    return pickle.loads(body)


def resolve_target(path: str):
    module, _, name = path.partition(":")
    obj = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


class SideProcess:
    """A child interpreter (``python -m virtual_kc.sinks.side_process``) that hosts sinks and calls.

    ``preload``: modules it imports at once, while the parent goes on (``rerun``,
    ``virtual_kc.report.run_report``, ...). Use it as a context manager, or call :meth:`close`."""

    def __init__(self, preload=(), *, name="side"):
        self.name = name
        env = dict(os.environ)
        env["PYTHONUNBUFFERED"] = "1"
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "virtual_kc.sinks.side_process", *preload],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, close_fds=True,
            bufsize=0)  # unbuffered: select() on the replies sees every byte not read yet
        # A pipe of PIPE_BYTES: while the child still imports, the run's steps wait in the kernel
        # (about 8 kB each), not in a blocked write; and they are the child's even if this
        # process dies right after writing them.
        _grow_pipe(self._proc.stdin)
        self._next_id = 0
        self._pending = {}  # request id -> reply, for replies read while waiting for another
        self._unawaited = set()  # requests whose success nobody waits for (their errors count)
        self._waiting_for = set()
        self._closed = False
        self.peak_rss_kb = None  # the child's peak resident set, reported when it exits
        # the step sent last (a strong reference, so that ``is`` cannot match a new object at
        # its address): a second sink of this child that gets the same step is told to write
        # the one it has ("write_last"), not sent it again
        self._last_step = None
        self._row_keys = None  # the CSV row's keys the child was sent last (see _write_step)
        self._packer = None  # see _write_step
        # requests of lazy sinks (see ``sink``) not sent yet, in order, and when the oldest came
        self._outbox: list = []
        self._outbox_since = 0.0

    # -- requests -------------------------------------------------------------------------------
    #: A lazy sink's writes wait here until this many requests wait, or the oldest is this old
    #: (checked at each request and each ``check()``), then go in one send with whatever request
    #: comes next: waking the child costs about 0.1 ms a send on this kind of host, more than
    #: pickling a step (docs/performance.md "Per-step output cost").
    BATCH_REQUESTS = 16
    BATCH_S = 0.02

    def _request(self, *msg, lazy: bool = False) -> int:
        """Send request ``msg`` (its kind, then its arguments) under a new id, after the lazy
        requests waiting (in one send). ``lazy``: it may wait too (see ``BATCH_REQUESTS``)."""
        if self._closed:
            raise SideProcessError(f"side process {self.name}: already closed")
        self._next_id += 1
        full = (msg[0], self._next_id) + msg[1:]
        if lazy:
            if not self._outbox:
                self._outbox_since = time.monotonic()
            self._outbox.append(full)
            if (len(self._outbox) >= self.BATCH_REQUESTS
                    or time.monotonic() - self._outbox_since >= self.BATCH_S):
                self._flush()
            return self._next_id
        if self._outbox:
            self._outbox.append(full)
            self._flush()
        else:
            self._send_now(full)
        return self._next_id

    def _flush(self) -> None:
        """Send the requests waiting, in one message (``batch``: the child takes them in order)."""
        box, self._outbox = self._outbox, []
        if box:
            self._send_now(box[0] if len(box) == 1 else ("batch", 0, box))

    def _send_now(self, msg) -> None:
        try:
            _send(self._proc.stdin, msg)
        except (BrokenPipeError, OSError, ValueError):
            self._raise_dead()

    def _raise_dead(self):
        code = self._proc.poll()
        raise SideProcessError(f"side process {self.name} ended unexpectedly"
                               + (f" (exit code {code})" if code is not None else ""))

    def _read_reply(self):
        try:
            return _recv(self._proc.stdout)
        except (EOFError, OSError, pickle.UnpicklingError):
            self._raise_dead()

    def _store(self, kind, got, payload, *, others_errors=True) -> None:
        if kind == "error" and (others_errors or got in self._waiting_for):
            # this request's, or an earlier one's: raise it now
            raise SideProcessError(f"in side process {self.name}: {payload}")
        if kind == "error":  # already unwinding from an earlier error: that one is reported
            return
        if got in self._unawaited:
            self._unawaited.discard(got)
        else:
            self._pending[got] = (kind, payload)

    def _wait(self, rid: int, *, others_errors=True):
        """The reply to request ``rid``. ``others_errors=False``: errors of other requests (an
        earlier write's, while the caller already unwinds from it) are not raised again."""
        self._waiting_for = {rid}
        try:
            while rid not in self._pending:
                self._store(*self._read_reply(), others_errors=others_errors)
        finally:
            self._waiting_for = set()
        kind, payload = self._pending.pop(rid)
        if kind == "error":
            raise SideProcessError(f"in side process {self.name}: {payload}")
        return payload

    def check(self) -> None:
        """Raise now if the child already reported an error for a request that expects no reply
        (a sink's ``write``); send the lazy requests waiting once the oldest is ``BATCH_S`` old."""
        if self._outbox and time.monotonic() - self._outbox_since >= self.BATCH_S:
            self._flush()
        while select.select([self._proc.stdout], [], [], 0)[0]:
            self._store(*self._read_reply())

    # -- API ------------------------------------------------------------------------------------
    def _request_unawaited(self, *msg) -> int:
        rid = self._request(*msg)
        self._unawaited.add(rid)
        return rid

    def submit(self, function: str, *args, **kwargs) -> "Call":
        """Call ``module:function(*args, **kwargs)`` in the child; ``.result()`` waits for it
        (a call whose result nobody asks for still raises its error at the next request)."""
        return Call(self, self._request("call", function, args, kwargs))

    def sink(self, factory: str, *, result_attributes=(), with_row: bool = False, lazy: bool = False,
             **kwargs) -> "RemoteSink":
        """A sink built in the child by ``module:factory(**kwargs)``, used like the real one here.

        Returns at once: the child builds it when it gets there (after its preloads); an error
        is raised at the next request. ``result_attributes``: attributes of the real sink copied
        onto this one when it closes. ``with_row``: the sink uses each step's CSV row
        (``virtual_kc.kc.rows.row_of``): when this process has made it already (the run's CSV
        sink writes first), it goes with the step and the child does not format it again.
        ``lazy``: its writes may wait here, up to ``BATCH_REQUESTS`` requests or ``BATCH_S``,
        and go with the next request in one send (its order kept with every other sink's): for
        a sink whose last steps a SIGKILL of this process may lose (the Rerun file), never for
        one that must hold every step the run's CSV holds (the recording)."""
        rid = self._request_unawaited("new", factory, kwargs)
        return RemoteSink(self, rid, factory, tuple(result_attributes), with_row=with_row, lazy=lazy)

    def _write_step(self, sid: int, step, with_row: bool, lazy: bool = False) -> None:
        """Send ``step`` to sink ``sid`` through this child's
        :class:`~virtual_kc.kc.stream.StepPacker` (its layout once, then its numbers), with the
        CSV row this process made for it when ``with_row`` (its keys only when they differ from
        the last ones sent: a run's columns stay the same). What the child was sent is recorded
        only once the send succeeded."""
        if self._packer is None:
            from ..kc.stream import StepPacker

            self._packer = StepPacker()
        row = ()
        if with_row:
            from ..kc.rows import cached_row

            made = cached_row(step)
            if made is not None:
                keys = tuple(made)
                row = (None if keys == self._row_keys else keys, tuple(made.values()))
        packed = self._packer.pack(step)
        self._request("write", sid, self._packer.message(packed), *row, lazy=lazy)
        self._packer.sent(packed)
        if row and row[0] is not None:
            self._row_keys = row[0]

    def close(self, timeout_s: float = 30.0) -> None:
        """Let the child exit (after it finished everything asked of it)."""
        if self._closed:
            return
        try:
            rid = self._request("quit")
            self.peak_rss_kb = self._wait(rid)
        except SideProcessError:
            pass
        finally:
            self._closed = True
            for f in (self._proc.stdin, self._proc.stdout):
                try:
                    f.close()
                except OSError:
                    pass
            try:
                self._proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()

    def discard(self) -> None:
        """End the child now, without waiting for it: for a side process that was never given
        anything that must be finished (a run that stopped on bad input). No-op once closed."""
        if self._closed:
            return
        self._closed = True
        self._outbox = []
        self._proc.kill()
        for f in (self._proc.stdin, self._proc.stdout):
            try:
                f.close()
            except OSError:
                pass
        self._proc.wait()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class Call:
    """A call running in a side process."""

    def __init__(self, side: SideProcess, rid: int):
        self._side, self._rid = side, rid

    def result(self):
        """Wait for the call's result (once: it is not kept after that)."""
        return self._side._wait(self._rid)


class RemoteSink:
    """Stands for a sink that lives in a :class:`SideProcess` (``open``/``write``/``close`` and
    the context-manager protocol, like every sink)."""

    def __init__(self, side: SideProcess, sid: int, factory: str, result_attributes: tuple, *,
                 with_row: bool = False, lazy: bool = False):
        self._side, self._sid, self.factory = side, sid, factory
        self._result_attributes = result_attributes
        self._with_row = with_row
        self._lazy = lazy  # see SideProcess.sink
        self._open = False

    def __enter__(self):
        self._side._request_unawaited("enter", self._sid)  # an error comes with the next request
        self._open = True
        return self

    def write(self, step) -> None:
        side = self._side
        side.check()
        if step is side._last_step:  # another sink of this child has it already: not pickled again
            side._request("write_last", self._sid, lazy=self._lazy)
            return
        side._last_step = None  # a failed send must not leave the old step standing for this one
        side._write_step(self._sid, step, self._with_row, self._lazy)
        side._last_step = step

    def call(self, method: str, *args, lazy: bool | None = None) -> None:
        """``sink.method(*args)`` on the real sink, in order with its writes; like ``write``, no
        reply is awaited (an error is raised at the next request, and the sink gets nothing
        more), and for a lazy sink the call may wait here like its writes (``lazy``: this call's
        choice instead of the sink's; ``False``: now, with what waits before it). The arguments must
        pickle: a forwarding sink here sends what it made for the real one (e.g.
        :class:`~virtual_kc.sinks.mcap_sink.ForwardingMcapSink`, the serialized messages of a
        step)."""
        side = self._side
        side.check()
        side._request("call_sink", self._sid, method, args, lazy=self._lazy if lazy is None else lazy)

    def __exit__(self, exc_type, exc, tb):
        if not self._open:
            return False
        self._open = False
        # the exception itself may not pickle: its type name and text are enough for the sink
        kind = None if exc_type is None else exc_type.__name__
        attrs = self._side._wait(self._side._request("exit", self._sid, kind,
                                                     None if exc is None else str(exc),
                                                     self._result_attributes),
                                 others_errors=exc_type is None)
        for k, v in (attrs or {}).items():
            setattr(self, k, v)
        return False

    def close(self) -> None:
        self.__exit__(None, None, None)


def start_side_processes(rerun_file: bool = True, plots: bool = True) -> list:
    """The side processes of a run (``run_sequence(side_processes=...)``): one, which records the
    Rerun file and renders the plots and the drawing. Empty if it has no work or cannot start
    (the run then does everything itself). Started before the run (the ``rig`` does, before it
    imports rclpy), it imports rerun and matplotlib meanwhile.

    One, not two: a second renderer (the drawing beside the plots) measured slower on two cores
    (a lateral rig run 2.68 vs 2.39 s, median of 10), as its own matplotlib import costs more CPU
    than it saves."""
    if not (rerun_file or plots):
        return []
    report = ("virtual_kc.report.run_report", "matplotlib.figure", "matplotlib.backends.backend_agg")
    sides = []
    try:
        sides.append(SideProcess((("virtual_kc.sinks.rerun_sink",) if rerun_file else ())
                                 + (report if plots else ()), name="rerun and report"))
        if plots:
            sides[0].submit("virtual_kc.report.run_report:warm_up")  # fonts too, while the run solves
    except (OSError, SideProcessError):
        for side in sides:
            side.discard()
        return []
    return sides


@contextlib.contextmanager
def side_processes_for(rerun_file: bool = True, plots: bool = True):
    """:func:`start_side_processes` for the life of a command (``rig``, ``virtual-kc run``): the
    run closes them in order; one it never got to (bad input) is ended at once on the way out."""
    sides = start_side_processes(rerun_file, plots)
    try:
        yield sides
    finally:
        for side in sides:
            side.discard()  # no-op once closed


# ------------------------------------------------------------------------------------------------
# the child
# ------------------------------------------------------------------------------------------------
def _exit_all(sinks: dict, entered: set, exc_type=KeyboardInterrupt, text="") -> None:
    for sid in sorted(entered, reverse=True):
        try:
            sinks[sid].__exit__(exc_type, exc_type(text), None)
        except Exception:  # noqa: BLE001 - the parent is gone: nobody to tell
            traceback.print_exc()
    entered.clear()


def _child(preload) -> int:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C: the parent closes us in order
    replies = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # a stray print goes to stderr, not into the replies
    sys.stdout = sys.stderr
    requests = sys.stdin.buffer
    parent_gone = False

    def reply(kind, rid, payload) -> None:
        nonlocal parent_gone
        if parent_gone:
            return
        try:
            _send(replies, (kind, rid, payload))
        except (BrokenPipeError, OSError):
            # the parent died: what it sent before is still in the pipe, and is done to the end
            parent_gone = True

    for module in preload:
        importlib.import_module(module)
    import gc

    # what the imports made lives as long as this process: out of the collector's full passes,
    # which would otherwise walk rerun's and matplotlib's objects again every few thousand steps
    gc.freeze()
    sinks, entered, broken = {}, set(), set()
    last_step = None  # the step of the last "write", for "write_last"
    row_keys = None  # the keys of the CSV rows the parent sends with the steps
    unpacker = None  # the StepUnpacker of the steps the parent sends (their layout once)
    queued = collections.deque()  # the requests of a batch not taken yet
    while True:
        if queued:
            msg = queued.popleft()
        else:
            try:
                msg = _recv(requests)
            except EOFError:  # the parent died without closing us: close what is open, as interrupted
                from virtual_kc.signals import ParentProcessEnded

                _exit_all(sinks, entered, ParentProcessEnded,
                          "the parent process ended without closing its side process")
                return 1
        kind, rid = msg[0], msg[1]
        if kind == "batch":  # requests sent together (SideProcess._flush), taken in order
            queued.extend(msg[2])
            continue
        try:
            if kind == "new":
                factory, kwargs = msg[2], msg[3]
                sinks[rid] = resolve_target(factory)(**kwargs)
                result = None
            elif kind == "enter":
                sinks[msg[2]].__enter__()
                entered.add(msg[2])
                result = None
            elif kind in ("write", "write_last"):
                if kind == "write":
                    if unpacker is None:
                        from ..kc.stream import StepUnpacker

                        unpacker = StepUnpacker()
                    last_step = unpacker.unpack(msg[3])
                    if len(msg) > 4:  # the step's CSV row, made by the parent: not formatted again
                        from ..kc.rows import remember_row

                        if msg[4] is not None:
                            row_keys = msg[4]
                        remember_row(last_step, dict(zip(row_keys, msg[5])))
                _feed(sinks, broken, msg[2], "write", (last_step,))
                continue  # no reply unless it fails
            elif kind == "call_sink":  # a method of the sink, in order with its writes
                _feed(sinks, broken, msg[2], msg[3], msg[4])
                continue  # no reply unless it fails
            elif kind == "exit":
                sid, exc_name, text = msg[2], msg[3], msg[4]
                entered.discard(sid)
                sink = sinks.pop(sid)
                if exc_name is None:
                    sink.__exit__(None, None, None)
                else:
                    etype = _exception_type(exc_name)
                    sink.__exit__(etype, etype(text or ""), None)
                result = {a: getattr(sink, a, None) for a in msg[5]}
            elif kind == "call":
                result = resolve_target(msg[2])(*msg[3], **msg[4])
            elif kind == "quit":
                import resource

                _exit_all(sinks, entered)  # every sink is closed (flushed) by now
                reply("ok", rid, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
                sys.stderr.flush()
                # no interpreter teardown (0.2 to 0.3 s with rerun and matplotlib loaded):
                # everything this process wrote is closed, and the parent waits for the exit
                os._exit(0)
            else:
                raise ValueError(f"unknown request {kind!r}")
        except Exception as e:  # noqa: BLE001 - reported to the parent, which raises it
            reply("error", rid, f"{type(e).__name__}: {e}\n{traceback.format_exc()}")
            continue
        reply("ok", rid, result)


def _feed(sinks: dict, broken: set, sid: int, method: str, args: tuple) -> None:
    """``sinks[sid].method(*args)`` (a write, or a method ``RemoteSink.call`` asked for), unless
    the sink failed before: after a failed call it gets nothing more."""
    if sid in broken:
        return
    try:
        getattr(sinks[sid], method)(*args)
    except Exception:
        broken.add(sid)
        raise


def _exception_type(name: str):
    """The parent's exception, by name, for a sink's ``__exit__`` (other types: RuntimeError)."""
    if name == "KeyboardInterrupt":
        return KeyboardInterrupt
    if name == "RunTerminated":
        from virtual_kc.signals import RunTerminated

        return RunTerminated
    return RuntimeError


if __name__ == "__main__":
    sys.exit(_child(sys.argv[1:]))
