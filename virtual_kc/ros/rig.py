"""``rig``: the virtual K&C rig as a ROS 2 node.

    rig --sequence lateral.yaml [--model M] [--out DIR] [--rate HZ] [--wait-for-subscribers N]
        [--hold] [--no-mcap] [--no-rerun] [--rerun file|spawn|connect ADDR|serve]
        [--exaggerate N] [--on-failure stop|continue] [--force] [--debug]
        [--ros-args -p sequence:=lateral.yaml -r __ns:=/front_left ...]

rclpy is imported inside :func:`main`, never at module import, so ``rig --help`` works anywhere.
"""
from __future__ import annotations

import argparse
import sys

PROG = "rig"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Virtual K&C rig as a ROS 2 node: runs a K&C test sequence on a suspension model, "
                    "publishes every step on ROS topics (SI units, REP-103) and writes the run folder "
                    "(results.csv, summary.json, report, MCAP, Rerun).",
        epilog="Every option is also a ROS parameter: --ros-args -p sequence:=lateral.yaml "
               "-p rate:=10.0 -p wait_for_subscribers:=1 ... Command-line options win over parameters. "
               "Standard remapping works: --ros-args -r __ns:=/front_left (default namespace /virtual_kc).")
    p.add_argument("--sequence", help="test sequence (path or bundled name, e.g. lateral.yaml); required")
    p.add_argument("--model", help="suspension model file (path or bundled name); default: the sequence's model")
    p.add_argument("--out", metavar="DIR", help="run folder (default: chosen by the run pipeline)")
    p.add_argument("--rate", type=float, metavar="HZ",
                   help="publish at most HZ steps per second (default: as fast as the solver goes)")
    p.add_argument("--wait-for-subscribers", type=int, default=None, metavar="N",
                   help="before the first step, wait until N subscribers are on the status topic")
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
    p.add_argument("--debug", action="store_true", default=None, help="tracebacks and debug logging")
    return p


def main(argv=None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    args_wo_ros = _strip_ros_args(list(argv))
    build_parser().parse_args(args_wo_ros)
    print(f"{PROG}: the ROS node is not implemented yet", file=sys.stderr)
    return 2


def _strip_ros_args(argv):
    """argv without ``--ros-args ... [--]`` sections (what rclpy.utilities.remove_ros_args does)."""
    out, inside = [], False
    for a in argv:
        if a == "--ros-args":
            inside = True
        elif inside and a == "--":
            inside = False
        elif not inside:
            out.append(a)
    return out


if __name__ == "__main__":
    sys.exit(main())
