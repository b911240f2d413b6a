"""Ctrl-C and SIGTERM while compiled (numba) code runs end a run like anywhere else.

A signal handler that raises during a compiled solve surfaced as a SystemError ("returned a
result with an exception set", caused by the KeyboardInterrupt): the CLI then reported an internal
error and exit 1 instead of 130. Seen in 7 of 8 interrupts of a solve loop before the fix.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from virtual_kc.signals import RunTerminated, compiled_call, signal_raised_in
from virtual_kc.solver import kernel

HELPER = Path(__file__).parent / "helpers" / "solve_loop.py"


def _hidden(interrupt):
    """A SystemError caused by a SystemError caused by ``interrupt``, as numba leaves it."""
    try:
        try:
            try:
                raise interrupt
            except BaseException as e:
                raise SystemError("<function _numba_unpickle> returned a result with an exception set") from e
        except SystemError as e:
            raise SystemError("<CPUDispatcher newton_kernel> returned a result with an exception set") from e
    except SystemError as e:
        return e


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt(), RunTerminated()])
def test_the_interrupt_behind_a_system_error_is_raised_as_itself(interrupt):
    err = _hidden(interrupt)
    assert signal_raised_in(err) is interrupt

    @compiled_call
    def call():
        raise err

    with pytest.raises(type(interrupt)):
        call()


def test_a_system_error_of_its_own_stays_one():
    @compiled_call
    def call():
        raise SystemError("a real one")

    assert signal_raised_in(SystemError("x")) is None
    with pytest.raises(SystemError, match="a real one"):
        call()


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba is not installed")
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_compiled_solves_ends_the_process_cleanly(sig, code):
    """Two processes solving in a loop, each interrupted at another moment (the solve is most of
    the loop's time): every one exits with the signal's code."""
    for delay_s in (0.2, 0.6):
        proc = subprocess.Popen([sys.executable, str(HELPER)], stdout=subprocess.PIPE, text=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        try:
            assert proc.stdout.readline().strip() == "ready"
            time.sleep(delay_s)
            proc.send_signal(sig)
            out, _ = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert proc.returncode == code, (delay_s, out)
