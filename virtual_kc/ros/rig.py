"""``rig``: the virtual K&C rig as a ROS 2 node.

    rig --sequence lateral.yaml [--model M] [--out DIR] [--rate HZ] [--wait-for-subscribers N]
        [--hold] [--no-mcap] [--no-rerun] [--rerun file|spawn|connect ADDR|serve]
        [--exaggerate N] [--on-failure stop|continue] [--force] [--set NAME=VALUE ...] [--debug]
        [--ros-args -p sequence:=lateral.yaml -r __ns:=/front_left ...]

rclpy is imported inside :func:`main`, never at module import, so ``rig --help`` works anywhere.

Run as a program (``main()`` without ``argv``: the ``rig`` executable, ``ros2 run``), the process
ends with ``os._exit`` once every output is closed and ROS is shut down: the interpreter's own
teardown of numba, scipy, matplotlib, Rerun and rclpy (0.5 to 0.8 s) does nothing the rig needs.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import sys
import threading
import time
import traceback
from pathlib import Path

from virtual_kc.ros import strip_ros_args
from virtual_kc.ros.discovery import GRACE_WITHOUT_PROFILE_S, configure_discovery

PROG = "rig"
_IMPORTED = time.monotonic()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Virtual K&C rig as a ROS 2 node: runs a K&C test sequence on a suspension model, "
                    "publishes every step on ROS topics (SI units, REP-103) and writes the run folder "
                    "(results.csv, summary.json, report, MCAP, Rerun).",
        epilog="Every option is also a ROS parameter: --ros-args -p sequence:=lateral.yaml "
               "-p rate:=10.0 -p wait_for_subscribers:=1 ... Command-line options win over parameters; "
               "once the run starts each parameter holds the value in effect, and all but rate and "
               "hold (which take effect at once: ros2 param set /virtual_kc/rig rate 50) are read-only. "
               "Standard remapping works: --ros-args -r __ns:=/front_left (default namespace /virtual_kc).")
    p.add_argument("--sequence", help="test sequence (path or bundled name, e.g. lateral.yaml); required")
    p.add_argument("--model", help="suspension model file (path or bundled name); default: the sequence's model")
    p.add_argument("--out", metavar="DIR", help="run folder (default: chosen by the run pipeline)")
    p.add_argument("--rate", type=float, metavar="HZ",
                   help="publish at most HZ steps per second (default: as fast as the solver goes)")
    p.add_argument("--wait-for-subscribers", type=int, default=None, metavar="N",
                   help="before the first step, wait until N subscribers are there: N distinct "
                        "nodes that subscribe to any of the rig's topics (one 'ros2 topic echo' of "
                        "any topic, e.g. wheel/pose or bushings/<name>, counts as one)")
    p.add_argument("--hold", action="store_true", default=None,
                   help="after the last step stay up, the last state latched, until Ctrl-C")
    p.add_argument("--no-mcap", action="store_true", default=None, help="do not record an MCAP file")
    p.add_argument("--no-rerun", action="store_true", default=None, help="do not write a Rerun recording")
    p.add_argument("--rerun", nargs="+", metavar="MODE",
                   help="Rerun output: file (default: run.rrd in the run folder), spawn (viewer), "
                        "connect ADDR (a running viewer), serve (web viewer)")
    p.add_argument("--exaggerate", type=float, metavar="N",
                   help="magnification of the deformation in the 3D views (default 20)")
    p.add_argument("--on-failure", choices=("stop", "continue"), default=None,
                   help="what to do after a step fails to converge (default stop)")
    p.add_argument("--force", action="store_true", default=None, help="overwrite an existing run folder")
    p.add_argument("--set", action="append", default=None, metavar="NAME=VALUE", dest="set",
                   help="override a base value or a sweep bound of the sequence (repeatable): Fz_N=4367, "
                        "Fz_N=design (the wheel load at design height), sweep.Fy_N.to=6000 (docs/sequences.md); "
                        "as a parameter, separated by spaces: -p set:='Fz_N=4367 sweep.Fy_N.to=6000'")
    p.add_argument("--debug", action="store_true", default=None, help="tracebacks and debug logging")
    live = p.add_argument_group("live rig (docs/live_rig.md)")
    live.add_argument("--live", action="store_true", default=None,
                      help="instead of a sequence, solve each command on the command topic "
                           "(sensor_msgs/JointState: input/Fy_N, input/rack_m, ...) until Ctrl-C")
    live.add_argument("--wheel-pad", action="store_true", default=None,
                      help="live: displacement control, the command input input/wheel_travel_m")
    live.add_argument("--geometry-rate", type=float, metavar="HZ",
                      help="live: publish the geometry markers at most HZ times per second of "
                           "command stamps (default 20; 0: with every answer)")
    live.add_argument("--profile", choices=("full", "plant"), default=None,
                      help="live: full (default): every command gets the whole answer; plant: one "
                           "compact message on plant per command, the whole answer every --full-every")
    live.add_argument("--full-every", type=int, metavar="N",
                      help="live, plant profile: the whole answer of every N-th command (default 10)")
    return p


NODE_NAME = "rig"
DEFAULT_NAMESPACE = "/virtual_kc"
EXIT_OK, EXIT_STEP_FAILED, EXIT_BAD_INPUT, EXIT_SIGINT, EXIT_SIGTERM = 0, 1, 2, 130, 143

# ROS parameters: name -> (default, python type). Same names as the options (dashes -> underscores).
PARAMETERS = {
    "sequence": ("", str), "model": ("", str), "out": ("", str), "rate": (0.0, float),
    "wait_for_subscribers": (0, int), "hold": (False, bool), "no_mcap": (False, bool),
    "no_rerun": (False, bool), "rerun": ("file", str), "exaggerate": (20.0, float),
    "on_failure": ("stop", str), "force": (False, bool), "debug": (False, bool),
    "live": (False, bool), "wheel_pad": (False, bool), "geometry_rate": (20.0, float),
    "set": ("", str), "profile": ("full", str), "full_every": (10, int),
}


class BadInput(ValueError):
    """An option or parameter value that cannot be used."""


def _one_line(e: BaseException) -> str:
    return "; ".join(line.strip() for line in str(e).splitlines() if line.strip()) or type(e).__name__


def _coerce(name: str, value, kind):
    if value is None:
        return None
    try:
        if kind is bool:
            if isinstance(value, str):
                if value.lower() in ("true", "1", "yes", "on"):
                    return True
                if value.lower() in ("false", "0", "no", "off", ""):
                    return False
                raise ValueError(value)
            return bool(value)
        return kind(value)
    except (TypeError, ValueError):
        raise BadInput(f"parameter {name}: {value!r} is not a {kind.__name__}") from None


def settings(args: argparse.Namespace, node=None) -> dict:
    """Options merged with ROS parameters: a command-line option wins over a parameter."""
    from rcl_interfaces.msg import ParameterDescriptor

    cli = {
        "sequence": args.sequence, "model": args.model, "out": args.out, "rate": args.rate,
        "wait_for_subscribers": args.wait_for_subscribers, "hold": args.hold,
        "no_mcap": args.no_mcap, "no_rerun": args.no_rerun,
        "rerun": " ".join(args.rerun) if args.rerun else None, "exaggerate": args.exaggerate,
        "on_failure": args.on_failure, "force": args.force, "debug": args.debug,
        "live": args.live, "wheel_pad": args.wheel_pad, "geometry_rate": args.geometry_rate,
        "set": " ".join(args.set) if args.set else None,
        "profile": args.profile, "full_every": args.full_every,
    }
    out = {}
    for name, (default, kind) in PARAMETERS.items():
        value = default
        if node is not None:
            node.declare_parameter(name, default, ParameterDescriptor(dynamic_typing=True))
            value = node.get_parameter(name).value
        if cli[name] is not None:
            value = cli[name]
        out[name] = _coerce(name, value, kind)
    if out["live"] and out["set"]:
        raise BadInput("--set changes a sequence: the live rig has none")
    if out["live"] and out["sequence"]:
        raise BadInput("--live takes its loads from the command topic: give --live or --sequence, not both")
    if not out["sequence"] and not out["live"]:
        raise BadInput("no test sequence: give --sequence NAME (or -p sequence:=NAME), or --live")
    if out["profile"] not in ("full", "plant"):
        raise BadInput(f"--profile must be full or plant, got {out['profile']!r}")
    if out["profile"] != "full" and not out["live"]:
        raise BadInput("--profile plant is a profile of the live rig: give --live too")
    if out["full_every"] < 1:
        raise BadInput(f"--full-every must be >= 1, got {out['full_every']}")
    if not out["geometry_rate"] >= 0:
        raise BadInput(f"--geometry-rate must be >= 0 Hz, got {out['geometry_rate']:g}")
    if out["rate"] is not None and out["rate"] < 0:
        raise BadInput(f"--rate must be >= 0 Hz, got {out['rate']:g}")
    if out["wait_for_subscribers"] < 0:
        raise BadInput("--wait-for-subscribers must be >= 0")
    if out["on_failure"] not in ("stop", "continue"):
        raise BadInput(f"--on-failure must be stop or continue, got {out['on_failure']!r}")
    if not (out["exaggerate"] > 0):
        raise BadInput(f"--exaggerate must be > 0, got {out['exaggerate']:g}")
    out["rerun_mode"] = _rerun_mode(out)
    return out


def _rerun_mode(s: dict):
    """``None`` (no Rerun), ``"file"``, ``"spawn"``, ``"serve"`` or ``("connect", ADDR|None)``."""
    if s["no_rerun"]:
        return None
    words = (s["rerun"] or "file").split()
    mode = words[0]
    if mode not in ("file", "spawn", "connect", "serve"):
        raise BadInput(f"--rerun must be file, spawn, connect ADDR or serve; got {s['rerun']!r}")
    if mode == "connect":
        return ("connect", words[1] if len(words) > 1 else None)
    if len(words) > 1:
        raise BadInput(f"--rerun {mode} takes no address")
    return mode


_OWN_PROCESS = False  # main() runs as the executable (see freeze_start_up_objects)


def main(argv=None) -> int:
    """Entry point of ``rig`` (and ``ros2 run virtual_kc rig``); returns the exit code.

    Without ``argv`` (the executable) it reads ``sys.argv`` and ends the process with the exit
    code instead of returning (see :func:`_exit_now`)."""
    if argv is None:
        global _OWN_PROCESS
        _OWN_PROCESS = True
        rc = main(sys.argv[1:])
        _exit_now(rc)
    argv = list(argv)
    args = build_parser().parse_args(strip_ros_args(argv))  # --help exits here, before rclpy

    import signal

    # SIGTERM becomes the run pipeline's RunTerminated in the main thread: every finally closes
    # its outputs (CSV, MCAP, Rerun, report) as on Ctrl-C.
    from virtual_kc.signals import RunTerminated

    def on_sigterm(signum, frame):
        raise RunTerminated()

    previous = signal.signal(signal.SIGTERM, on_sigterm)
    # SIGINT stops the rig (KeyboardInterrupt, exit 130) even where it was started with SIGINT
    # ignored, as rclpy's own nodes do: a background job of a script (`rig --live & ... kill -INT
    # $!`) inherits SIGINT ignored, and ros2 launch stops its nodes with SIGINT first
    previous_int = signal.getsignal(signal.SIGINT)
    if previous_int is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # first of all: the run's side processes import rerun and matplotlib on the other core while
    # this one imports rclpy and the solver (virtual_kc.sinks.side_process)
    from virtual_kc.sinks.side_process import side_processes_for

    try:
        with side_processes_for(rerun_file=not args.no_rerun and not args.live
                                and (not args.rerun or args.rerun[0] == "file"),
                                plots=not args.live) as sides:
            return _main(args, argv, sides)
    except RunTerminated:
        return EXIT_SIGTERM
    except KeyboardInterrupt:
        return EXIT_SIGINT
    finally:
        signal.signal(signal.SIGTERM, previous)
        if previous_int is signal.SIG_IGN:
            signal.signal(signal.SIGINT, previous_int)


def _exit_now(rc: int):
    """End the process with ``rc`` at once (see the module docstring); the rig's outputs (run
    folder, MCAP, Rerun, ROS) are all closed when :func:`main` returns. Under coverage or a
    tracer the normal exit runs instead, so that their atexit handlers still write."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - a closed pipe: nothing more to say
            pass
    cov = getattr(sys.modules.get("coverage"), "Coverage", None)  # numba imports coverage
    if sys.gettrace() is not None or (cov is not None and cov.current() is not None):
        sys.exit(rc)
    import logging

    logging.shutdown()
    os._exit(rc)


@contextlib.contextmanager
def _ros_session(argv):
    """``rclpy.init()`` as a context (rclpy 7 / Jazzy's init() returns None): shuts down on exit.

    rclpy's own SIGINT/SIGTERM handlers are not installed: they would shut the context down
    under the running sequence; KeyboardInterrupt and RunTerminated end the run instead."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    discovery = configure_discovery()  # before rclpy.init(): Fast DDS reads it at the participant
    rclpy.init(args=[PROG] + list(argv), signal_handler_options=SignalHandlerOptions.NO)
    try:
        # when the rig joined the ROS graph (its DDS participant exists), and how
        yield time.monotonic(), discovery
    finally:
        rclpy.try_shutdown()
        # Finalise the context (its DDS participant) now, not whenever it is collected.
        from rclpy.utilities import get_default_context

        get_default_context().destroy()


def _main(args, argv, sides=()) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    debug = bool(args.debug)
    try:
        with _ros_session(argv) as (joined, discovery):
            node = rclpy.create_node(NODE_NAME, namespace=DEFAULT_NAMESPACE)
            log = node.get_logger()
            (log.info if debug else log.debug)(discovery.describe())  # --debug: say it
            executor = make_executor()
            (log.info if debug else log.debug)(f"executor: {type(executor).__name__}")
            executor.add_node(node)
            stop = threading.Event()
            # Spins the node (parameter services, graph events) beside the run in the main thread.
            spinner = threading.Thread(target=_spin, args=(executor, stop), name="rig-spin",
                                       daemon=True)
            spinner.start()
            try:
                s = settings(args, node)
                debug = s["debug"]
                if s["live"]:  # virtual_kc.ros.live: commands in, equilibria out
                    from virtual_kc.ros.live import run_live

                    for side in sides:  # a sequence's Rerun and report helper: not needed
                        side.discard()
                    if s["profile"] == "plant":  # virtual_kc.ros.plant: one compact answer a command
                        from virtual_kc.ros.plant import PlantRig

                        return run_live(node, s, rig_class=PlantRig)
                    return run_live(node, s)
                return run_rig(node, s, joined=joined, grace_s=discovery.grace_s, sides=sides)
            finally:
                stop.set()
                executor.wake()  # out of spin_once's wait now, not at its 0.1 s timeout
                spinner.join(timeout=5.0)
                executor.shutdown(timeout_sec=2.0)
                node.destroy_node()
    except ExternalShutdownException:
        return EXIT_SIGINT
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as e:  # noqa: BLE001 - one line for users, the traceback with --debug
        if debug:
            traceback.print_exc()
        rc = EXIT_BAD_INPUT if _is_bad_input(e) else EXIT_STEP_FAILED
        print(f"{PROG}: error: {_one_line(e)}", file=sys.stderr, flush=True)
        return rc


#: ``VIRTUAL_KC_EXECUTOR=single``: spin the node with rclpy's SingleThreadedExecutor instead of
#: the EventsExecutor (rclpy.experimental, in C++), e.g. should the latter misbehave somewhere;
#: ``events`` (or unset): the EventsExecutor where rclpy has it; anything else is bad input.
EXECUTOR_ENV = "VIRTUAL_KC_EXECUTOR"


def make_executor():
    """The executor that spins the rig's node: rclpy's EventsExecutor when this rclpy has it
    (Jazzy's does, as ``rclpy.experimental``) and ``VIRTUAL_KC_EXECUTOR`` is not ``single``, else
    the SingleThreadedExecutor. The EventsExecutor dispatches in C++: the live rig handles a
    command with about 0.3 ms less Python around it, which at 300 Hz of commands is the
    difference between keeping up and falling behind (docs/live_rig.md)."""
    import os

    from rclpy.executors import SingleThreadedExecutor

    raw = os.environ.get(EXECUTOR_ENV, "")
    choice = raw.strip().lower()
    if choice not in ("", "events", "single"):
        raise BadInput(f"environment variable {EXECUTOR_ENV}: found {raw!r}; expected 'events' or 'single' "
                       "(or unset: events where rclpy has it)")
    if choice != "single":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor()
    return SingleThreadedExecutor()


def _spin(executor, stop: threading.Event) -> None:
    from rclpy.executors import ExternalShutdownException

    try:
        while not stop.is_set() and executor.context.ok():
            executor.spin_once(timeout_sec=0.1)
    except (ExternalShutdownException, Exception):  # noqa: BLE001 - shutting down
        pass


def _is_bad_input(e: BaseException) -> bool:
    from virtual_kc.errors import ConfigError
    from virtual_kc.apps.run import OutputExistsError

    return isinstance(e, (BadInput, ConfigError, OutputExistsError, FileNotFoundError,
                          FileExistsError, IsADirectoryError, NotADirectoryError))


def _publish_parameters(node, s: dict, *, model: str, out: str, sink) -> dict:
    """Every ROS parameter set to the value in effect (virtual_kc.ros.parameters); returns the
    live values of the dynamic ones (``rate``, ``hold``), which their parameters change."""
    from virtual_kc.ros.parameters import hold_in_effect

    values = {name: s[name] for name in PARAMETERS}
    values.update(model=model, out=out)
    live = {"rate": s["rate"], "hold": bool(s["hold"])}

    def on_change(name, value):
        if name == "rate":
            sink.set_rate(value or None)
        live[name] = value
        node.get_logger().info(f"parameter {name} set to {value!r}")

    help_of = {a.dest: a.help for a in build_parser()._actions if a.help}
    hold_in_effect(node, values, help_of, on_change)
    return live


#: Then, if other nodes are in the graph: until the subscription counts of every topic have
#: not changed for this long (at most DISCOVERY_SETTLE_MAX_S), and every reader acknowledged.
DISCOVERY_SETTLE_S = 0.4
DISCOVERY_SETTLE_MAX_S = 3.0


def _discovery_grace(node, sink, joined: float | None, grace_s: float) -> None:
    """Keep the publishers until subscribers that existed before the rig have matched.

    At least ``grace_s`` from joining the graph (virtual_kc.ros.discovery says how long a
    participant that was already running may take to discover the rig), then the settling above."""

    if joined is None or grace_s <= 0:
        return
    left = joined + grace_s - time.monotonic()
    if left > 0:
        time.sleep(left)
    me = (node.get_name(), node.get_namespace())
    if not any(tuple(n) != me for n in node.get_node_names_and_namespaces()):
        return  # nobody else in the graph: nothing to wait for
    pubs = list(sink.publishers.values())
    counts, stable_since = None, time.monotonic()
    end = time.monotonic() + DISCOVERY_SETTLE_MAX_S
    while time.monotonic() < end:
        now = [p.get_subscription_count() for p in pubs]
        if now != counts:
            counts, stable_since = now, time.monotonic()
        elif time.monotonic() - stable_since >= DISCOVERY_SETTLE_S:
            break
        time.sleep(0.02)


def process_start_monotonic() -> float:
    """``time.monotonic()`` when this process started (Linux: from /proc, 10 ms resolution; else
    when this module was imported)."""
    try:
        stat = Path("/proc/self/stat").read_text()
        start_ticks = int(stat.rsplit(")", 1)[1].split()[19])
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK")
        return time.monotonic() - age
    except (OSError, ValueError, IndexError, AttributeError):
        return _IMPORTED


def timeline_text(timeline: dict, joined: float | None) -> str:
    """One line: when each phase of the run ended, in seconds since the process started."""
    from virtual_kc.apps.run import TIMELINE

    t0 = process_start_monotonic()
    label = {"started": "run started"}
    marks = ([("joined the ROS graph", joined)] if joined is not None else []) + [
        (label.get(k, k.replace("_", " ")), timeline[k]) for k in TIMELINE if k in timeline]
    marks.append(("subscribers served", time.monotonic()))
    return "timeline (s since the process started): " + ", ".join(f"{k} {v - t0:.2f}" for k, v in marks)


def run_rig(node, s: dict, *, joined: float | None = None,
            grace_s: float = GRACE_WITHOUT_PROFILE_S, sides=True) -> int:
    """Run the sequence with the ROS publisher as an extra sink of the run pipeline.

    ``joined``: ``time.monotonic()`` when the rig joined the ROS graph; without
    ``wait_for_subscribers`` or ``hold`` the publishers stay at least ``grace_s`` from then
    (see virtual_kc.ros.discovery), so that a subscriber started before the rig gets every step.
    ``sides``: the run's side processes, started already, or True to start them now."""
    from virtual_kc.apps.run import default_run_dir, freeze_start_up_objects, kernel_compile_note, run_sequence
    from virtual_kc.kc.runner import resolve_model
    from virtual_kc.kc.sequence_file import load_sequence
    from virtual_kc.sinks.ros_messages import PublishContext, use_context
    from virtual_kc.sinks.ros_setup import setup_text
    from virtual_kc.sinks.ros_topics import StepClock, topic_specs
    from virtual_kc.sinks.ros_sink import RosPublisherSink

    from virtual_kc.kc.runner import resolve_design
    from virtual_kc.kc.trim import apply_overrides, parse_set

    log = node.get_logger()
    sequence = apply_overrides(load_sequence(s["sequence"]), parse_set((s.get("set") or "").split(), "set"))
    model = resolve_model(s["model"] or None, sequence)
    sequence.check_model(model)
    sequence = resolve_design(sequence, model)  # Fz_N: design -> the model's wheel load at design height
    n_steps = sequence.n_steps
    rate = s["rate"] or None
    ctx = PublishContext(namespace=node.get_namespace(), clock=StepClock.for_rate(rate))
    from virtual_kc.sinks.ros_messages import layout_of_model
    for spec in topic_specs(**layout_of_model(model)):
        ctx.topic_names[spec.name] = node.resolve_topic_name(spec.name)
    sink = RosPublisherSink(node, model=model, n_steps=n_steps, setup=setup_text(model, sequence),
                            rate=rate, wait_for_subscribers=s["wait_for_subscribers"],
                            context=ctx, keep_publishers=True)
    # the run folder chosen now (as run_sequence would), so that the parameter `out` shows it
    out_dir = s["out"] or str(default_run_dir(sequence.name))
    live = _publish_parameters(node, s, model=s["model"] or str(model.file), out=out_dir, sink=sink)
    if s["wait_for_subscribers"]:
        log.info(f"waiting for {s['wait_for_subscribers']} subscriber(s): distinct nodes on any "
                 f"of the rig's topics (e.g. {ctx.topic('wheel/pose')})")
    log.info(f"{sequence.name}: {n_steps} steps on {getattr(model, 'name', 'model')}, topics "
             f"under {node.get_namespace()}")
    note = kernel_compile_note()
    if note:  # also on the run's progress line (a terminal)
        log.info(note)
    extra_sinks = [sink]
    rerun = s["rerun_mode"]
    rerun_address = None
    if isinstance(rerun, tuple):  # ("connect", ADDR)
        rerun, rerun_address = rerun
    if _OWN_PROCESS:  # the executable: this process ends with the run
        freeze_start_up_objects()
    try:
        with use_context(ctx):
            outcome = run_sequence(
                sequence, model=model, out_dir=out_dir, force=s["force"],
                on_failure=s["on_failure"], extra_sinks=extra_sinks, mcap=not s["no_mcap"],
                rerun=rerun, rerun_address=rerun_address, exaggerate=s["exaggerate"],
                side_processes=sides)
        rc = EXIT_OK if outcome.exit_code == 0 else EXIT_STEP_FAILED
        print(f"{PROG}: {outcome.status or ('done' if rc == EXIT_OK else 'a step failed')}: "
              f"{outcome.solved}/{outcome.planned} steps, {len(outcome.failed)} failed; "
              f"run folder {outcome.run_dir}", flush=True)
        # then what `virtual-kc run` prints: the static load, the gradients, failures, notes, the
        # validity line and the run folder
        from virtual_kc.apps.run import print_run_outcome
        print_run_outcome(outcome, prefix=f"{PROG}: ")
        sys.stdout.flush()
        # The publishers outlive run_sequence (keep_publishers): a subscriber that matched while
        # the run folder was being written still gets the transient-local history; wait for it.
        if not s["wait_for_subscribers"] and not live["hold"]:
            _discovery_grace(node, sink, joined, grace_s)
        sink.wait_for_acks()
        if s["debug"]:
            print(f"{PROG}: {timeline_text(outcome.timeline, joined)}", file=sys.stderr, flush=True)
        if live["hold"]:
            log.info("holding the last state (transient-local topics); Ctrl-C (or "
                     f"`ros2 param set {node.get_fully_qualified_name()} hold false`) to exit")
            try:
                while live["hold"]:
                    time.sleep(0.1)
            except KeyboardInterrupt:  # the normal end of --hold: exit with the run's code
                pass
        return rc
    finally:
        sink.destroy()


if __name__ == "__main__":
    sys.exit(main())
