"""``virtual-kc run --commands RUN_FOLDER``: the full answer of every command of a live session.

A live session (``rig --live``, either profile) records every command it took in its run
folder's bag (``bag/``, topic ``<namespace>/command``, the bytes received), and the plant profile
every plant answer (``<namespace>/plant``). This replays the commands, in the order the rig took
them, through the plant profile's chain (:func:`virtual_kc.kc.plant.rebuild`: the same parsing,
the same warm starts, so the same bits) on the session's ``model.yaml`` (with the wheel pad if
its ``sequence.yaml`` has the travel input), and writes a run folder with the full answer of every
command, stamped with its command's stamp:

- ``results.csv``: one row per command answered (the columns of a live session's);
- ``bag/``: the full answer's messages (every per-step topic, as the full profile publishes
  them), the commands, and the plant answers rebuilt (``<namespace>/plant``);
- ``model.yaml`` (and an axle's ``corners/``), ``sequence.yaml``: the session's;
- ``commands.json``: the check of the rebuild against the recording: how many plant answers were
  compared and how many differ in any bit (none, for a plant session of this code).

Exit 0 when every recorded plant answer is rebuilt bit for bit (or there were none to compare),
1 otherwise.
"""
from __future__ import annotations

import json
from pathlib import Path

from ..errors import VirtualKCError

COMMAND_SUFFIX = "/command"
PLANT_SUFFIX = "/plant"


class CommandsError(VirtualKCError, ValueError):
    """A run folder that does not hold a live session's commands."""


def recorded(run_folder: Path) -> dict:
    """The session of ``run_folder``: ``namespace``, ``commands`` (``[(log time ns, bytes)]`` in
    the order recorded), ``plant`` (``{stamp_ns: [bytes, ...]}``, the plant answers of each stamp
    in order)."""
    from ..sinks.mcap_reader import iter_messages

    bag = run_folder / "bag"
    if not bag.is_dir():
        raise CommandsError(f"{run_folder}: found no bag/ folder; expected the run folder of a live "
                            "session (rig --live), which records its commands there")
    commands, plant, namespace = [], {}, None
    for m in iter_messages(bag, recover=True):
        if m.msgtype != "sensor_msgs/msg/JointState":
            continue
        if m.topic.endswith(COMMAND_SUFFIX):
            namespace = m.topic[:-len(COMMAND_SUFFIX)]
            commands.append((m.log_time_ns, bytes(m.data)))
        elif m.topic.endswith(PLANT_SUFFIX):
            plant.setdefault(m.log_time_ns, []).append(bytes(m.data))
    if namespace is None:
        raise CommandsError(f"{bag}: found no commands (no topic <namespace>/command); expected the "
                            "bag of a live session (rig --live)")
    return {"namespace": namespace, "commands": commands, "plant": plant}


#: What a rebuild writes: ``--force`` removes these (and nothing else) from an existing folder.
REBUILD_FILES = ("results.csv", "results.csv.partial", "model.yaml", "sequence.yaml", "commands.json")
REBUILD_DIRS = ("bag", "corners")


_UNREADABLE = (["<not a sensor_msgs/JointState>"], [0.0])  # refused again, as the rig refused it


def _command(data: bytes):
    """``(names, values)`` of a recorded command as the rig read it: from its CDR, else through
    rclpy (when installed) as the rig does; one the rig refused before parsing (unreadable, a
    negative stamp) gives names that are refused again."""
    from ..sinks.cdr import decode_joint_state

    fields = decode_joint_state(data)
    if fields is None:
        try:
            from rclpy.serialization import deserialize_message
            from sensor_msgs.msg import JointState

            msg = deserialize_message(data, JointState)
            fields = (msg.header.stamp.sec, msg.header.stamp.nanosec, list(msg.name), list(msg.position))
        except Exception:  # noqa: BLE001 - no rclpy, or not a JointState: the rig refused it
            return _UNREADABLE
    if fields[0] < 0:
        return _UNREADABLE
    return fields[2], fields[3]


def run_commands(run_folder, *, out_dir=None, force: bool = False, runs_root="runs") -> dict:
    """Rebuild the full answers of the live session in ``run_folder`` into ``out_dir`` (default
    ``<runs_root>/commands-<YYYYmmdd-HHMMSS>``); returns the check (see the module docstring)."""
    from ..kc.live import live_sequence
    from ..kc.plant import NOT_CONVERGED, REJECTED, plant_names, rebuild
    from ..kc.sequence_file import load_sequence
    from ..model.loading import load_model
    from ..sinks.csv_sink import CsvSink
    from ..sinks.mcap_sink import make_mcap_sink
    from ..sinks.plant import PLANT_MSGTYPE, PLANT_TOPIC, PlantPacker
    from ..sinks.ros_messages import PublishContext
    from ..sinks.ros_setup import setup_text
    from ..sinks.ros_topics import COMMAND_TOPIC, CommandClock, command_qos, live_qos
    from .run import default_run_dir, prepare_run_dir, write_model_files

    run_folder = Path(run_folder)
    model_file = run_folder / "model.yaml"
    if not model_file.is_file():
        raise CommandsError(f"{run_folder}: found no model.yaml; expected the run folder of a live session")
    session = recorded(run_folder)
    model = load_model(model_file)
    seq_file = run_folder / "sequence.yaml"
    wheel_pad = seq_file.is_file() and "wheel_travel_mm" in load_sequence(seq_file).inputs
    sequence = live_sequence(model, wheel_pad)
    out = Path(out_dir) if out_dir is not None else default_run_dir("commands", runs_root)
    prepare_run_dir(out, force, REBUILD_FILES, REBUILD_DIRS)
    write_model_files(out, model)
    (out / "sequence.yaml").write_text(sequence.text, encoding="utf-8")
    clock = CommandClock()
    ctx = PublishContext(namespace=session["namespace"], clock=clock, geometry_period_ns=0)
    qos, cqos = live_qos(), command_qos()
    mcap = make_mcap_sink(out, model, sequence, context=ctx, setup=setup_text(model, sequence), qos=qos,
                          n_steps=0, extra_metadata={"live": "true", "n_steps": "", "rebuilt_from": str(run_folder),
                                                     "stamp": "the header.stamp of the command answered"})
    csv = CsvSink(out / "results.csv")
    packer = PlantPacker(plant_names(model))
    check = {"run_folder": str(run_folder), "commands": len(session["commands"]), "answered": 0,
             "not_converged": 0, "rejected": 0, "plant_compared": 0, "plant_differ": 0,
             "first_differ_stamp_ns": None}
    live_plant = session["plant"]
    with csv, mcap:
        mcap.register_topics([(COMMAND_TOPIC, "sensor_msgs/msg/JointState", cqos)])
        answers = rebuild(model, (_command(data) for _, data in session["commands"]), wheel_pad=wheel_pad)
        for (stamp, data), (status, values, step, _err) in zip(session["commands"], answers):
            mcap.write_serialized(COMMAND_TOPIC, "sensor_msgs/msg/JointState", data, stamp, cqos)
            if status == REJECTED:
                check["rejected"] += 1
            else:
                clock.set(step.index, stamp)
                mcap.write(step)
                csv.write(step)
                check["not_converged" if status == NOT_CONVERGED else "answered"] += 1
            cdr = packer.pack(stamp, values)
            mcap.write_serialized(PLANT_TOPIC, PLANT_MSGTYPE, cdr, stamp, qos)
            recorded_answers = live_plant.get(stamp)
            if recorded_answers:
                check["plant_compared"] += 1
                if recorded_answers.pop(0) != cdr:
                    check["plant_differ"] += 1
                    if check["first_differ_stamp_ns"] is None:
                        check["first_differ_stamp_ns"] = stamp
    (out / "commands.json").write_text(json.dumps(check, indent=1) + "\n", encoding="utf-8")
    check["out"] = str(out)
    return check


__all__ = ["run_commands", "recorded", "CommandsError"]
