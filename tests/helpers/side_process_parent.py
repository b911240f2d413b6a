"""A parent that hosts LabelFile in a side process, writes the pickled steps in STEPS, prints the
side process's pid and then WROTE <n> after each step, and sleeps (the test SIGKILLs it).

Usage: python side_process_parent.py STEPS.pickle OUT.jsonl
"""
import pickle
import sys
import time

from virtual_kc.sinks.side_process import SideProcess


def main(steps_path, out_path):
    steps = pickle.loads(open(steps_path, "rb").read())
    side = SideProcess(("sinks_for_tests",))
    print(f"PID {side._proc.pid}", flush=True)
    sink = side.sink("sinks_for_tests:LabelFile", path=out_path)
    sink.__enter__()
    for n, step in enumerate(steps, 1):
        sink.write(step)
        print(f"WROTE {n}", flush=True)
    time.sleep(60)


if __name__ == "__main__":
    main(*sys.argv[1:])
