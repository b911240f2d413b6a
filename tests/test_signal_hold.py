"""SignalHold: the run loop's hold of SIGINT and SIGTERM, its handlers set once per loop.

Each step of a run is solved and handed to every sink inside a body of the hold, so a signal
ends the run between two steps (tests/test_run_cli.py checks that end to end)."""
from __future__ import annotations

import signal

import pytest

from virtual_kc.signals import SignalHold, hold_signals


def test_a_signal_during_a_body_is_delivered_when_it_ends():
    done = []
    with pytest.raises(KeyboardInterrupt):
        with SignalHold() as hold:
            for k in range(3):
                with hold.body:
                    if k == 1:
                        signal.raise_signal(signal.SIGINT)
                    done.append(k)  # the body still ends
    assert done == [0, 1]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_a_signal_between_bodies_is_delivered_when_the_next_begins():
    done = []
    with pytest.raises(KeyboardInterrupt):
        with SignalHold() as hold:
            for k in range(3):
                with hold.body:
                    done.append(k)
                if k == 0:
                    signal.raise_signal(signal.SIGINT)  # e.g. while the progress bar is drawn
    assert done == [0]


def test_a_handler_that_does_not_raise_leaves_the_loop_held():
    seen = []
    previous = signal.signal(signal.SIGTERM, lambda n, f: seen.append(n))
    try:
        with SignalHold() as hold:
            with hold.body:
                signal.raise_signal(signal.SIGTERM)
                assert seen == []  # held
            assert seen == [signal.SIGTERM]  # delivered to the handler before the hold
            with hold.body:
                signal.raise_signal(signal.SIGTERM)
                assert seen == [signal.SIGTERM]  # held again
        assert seen == [signal.SIGTERM] * 2
        assert signal.getsignal(signal.SIGTERM) is not None
        signal.raise_signal(signal.SIGTERM)
        assert len(seen) == 3  # the handler before the loop is back
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_inside_another_hold_it_holds_nothing_itself():
    with pytest.raises(KeyboardInterrupt):
        with hold_signals():
            with SignalHold() as hold:
                with hold.body:
                    signal.raise_signal(signal.SIGINT)
                with hold.body:
                    pass
            reached = True  # the outer hold delivers when it ends
    assert reached
