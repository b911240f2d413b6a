"""Solve one load case of an axle over and over until a signal comes (tests/test_signals.py).

SIGTERM raises RunTerminated, as in the CLI and the rig. Exit 130 on KeyboardInterrupt, 143 on
RunTerminated, 3 if the interrupt came out as anything else (a SystemError from compiled code).
"""
import signal
import sys

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.signals import RunTerminated
from virtual_kc.solver.loads import wheel_load


def _term(signum, frame):
    raise RunTerminated()


signal.signal(signal.SIGTERM, _term)
model = load_model("double_wishbone_axle.yaml")
load = LoadCase(loads=tuple(wheel_load(w, (0.0, -4000.0, 4709.0)) for w in model.wheels))
solve(model, load)
print("ready", flush=True)
try:
    while True:
        solve(model, load)
except KeyboardInterrupt:
    sys.exit(130)
except RunTerminated:
    sys.exit(143)
except BaseException as e:  # noqa: BLE001 - what the test must not see
    print(f"{type(e).__name__}: {e}", flush=True)
    sys.exit(3)
