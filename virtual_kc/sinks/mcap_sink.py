"""MCAP recorder sink: one rosbag2 bag per run, holding exactly what the rig publishes.

Layout: ``<run_dir>/bag/`` is a rosbag2 bag directory (``ros2 bag play <run_dir>/bag``,
``ros2 bag info``, rosbags' ``AnyReader`` and Foxglove open it):

* ``bag/bag_0.mcap``: profile ``ros2``, CDR messages on the rig's topics
  (:mod:`virtual_kc.sinks.ros_messages`, same topic names, QoS and header stamps as the live
  topics; log time = header stamp), the latched ``setup`` message, attachments ``model.yaml``
  and ``sequence.yaml`` (the resolved YAML), and a metadata record ``virtual_kc`` (version,
  frame, namespace, stamp period, number of steps, sha256 of the sequence and model texts,
  solver settings, recording start time); ``virtual_kc/run_meta`` (the run metadata of
  :func:`virtual_kc.kc.run_meta.run_meta` as JSON, which with the CSV rows on ``status`` determines
  ``summary.json``); and ``virtual_kc/run``, added at close (steps written, last index, end time,
  how the run ended).
* ``bag/metadata.yaml``: the rosbag2 BagMetadata, written at close.

Crash safety: a run's recorder (:func:`make_mcap_sink`) closes the chunk and hands it to the OS
when the last close is :data:`RUN_FLUSH_S` old or the step came that long after the one before
(checked after each step: a paced or slow run closes it every step) and when the chunk passes
:data:`CHUNK_BYTES`, so a SIGKILL loses at most the steps of the last 0.1 s plus the file's end (summary, footer, ``metadata.yaml``); a step is never half-written.
``McapSink(flush_every=1)`` (its default) closes it after every step instead, which cost more
than the step's solve (compressing and indexing a 12 kB chunk per step). ``iter_messages(path,
recover=True)`` and ``virtual-kc export`` read such a file. On an exception, SIGINT or SIGTERM the run pipeline closes the sink, which finishes the
file with every completed step.
"""
from __future__ import annotations

import hashlib
import json
import sys
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping

from virtual_kc import __version__
from virtual_kc.sinks.mcap_ros2 import Ros2McapWriter
from virtual_kc.sinks.ros_messages import PublishContext, current_context, hold_signals, layout_of_model
from virtual_kc.sinks.ros_setup import setup_message, setup_text, file_of, model_files_of, text_of
from virtual_kc.sinks.ros_topics import SETUP_TOPIC, StepClock, topic_specs

__all__ = ["BAG_DIRNAME", "METADATA_NAME", "RUN_METADATA_NAME", "RUN_META_NAME", "McapSink",
           "ForwardingMcapSink", "forwarding_mcap_sink", "make_mcap_sink", "mcap_path_of",
           "recording_subject"]

BAG_DIRNAME = "bag"
METADATA_NAME = "virtual_kc"
RUN_METADATA_NAME = "virtual_kc/run"
RUN_META_NAME = "virtual_kc/run_meta"  # key "json": virtual_kc.kc.run_meta.run_meta(...) as JSON
MODEL_ATTACHMENT = "model.yaml"
#: A run's recorder closes its chunk when the last close is this old (s): the steps of at most
#: this long are lost on SIGKILL (the live rig's, virtual_kc.ros.live, the same).
RUN_FLUSH_S = 0.1
#: A chunk is closed when its uncompressed size passes this (about 80 lateral steps).
CHUNK_BYTES = 1 << 20
SEQUENCE_ATTACHMENT = "sequence.yaml"


def mcap_path_of(run_dir: str | Path) -> Path:
    """The ``.mcap`` file of a run folder (``<run_dir>/bag/bag_0.mcap``)."""
    return Path(run_dir) / BAG_DIRNAME / f"{BAG_DIRNAME}_0.mcap"


def _sha256(text: str | None) -> str:
    return hashlib.sha256((text or "").encode("utf-8")).hexdigest()


def _n_steps(sequence: Any) -> int | None:
    if sequence is None:
        return None
    for attr in ("n_steps", "num_steps", "step_count"):
        v = getattr(sequence, attr, None)
        if callable(v):
            v = v()
        if isinstance(v, int):
            return v
    steps = getattr(sequence, "steps", None)
    if callable(steps):
        steps = steps()
    try:
        return len(steps) if steps is not None else None
    except TypeError:
        return None


def _solver_settings(sequence: Any) -> str:
    """The solver settings as JSON (from the sequence's ``solver``/``options`` if it has one)."""
    import dataclasses

    for attr in ("solver", "solver_options", "options"):
        v = getattr(sequence, attr, None)
        if v is None:
            continue
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            v = dataclasses.asdict(v)
        try:
            return json.dumps(v, sort_keys=True, default=repr)
        except (TypeError, ValueError):
            return json.dumps(repr(v))
    try:
        from virtual_kc.solver import SolverOptions

        d = SolverOptions()
        return json.dumps(dataclasses.asdict(d) if dataclasses.is_dataclass(d) else repr(d),
                          sort_keys=True, default=repr)
    except Exception:  # noqa: BLE001 - informational only
        return "{}"


def recording_subject(model: Any, sequence: Any = None) -> dict:
    """What a recording needs of its model and sequence, as plain (picklable) data: the model's
    files (``model.yaml`` and an axle's corner files), file and name; the topic layout; the
    sequence's text, file, name, solver settings and step count; the ``setup`` text. An
    :class:`McapSink` built from it (``subject=``) writes the same file as one given the model
    and the sequence: ``virtual-kc run`` builds its recorder in the side process this way."""
    return {"model_files": model_files_of(model), "model_file": file_of(model),
            "model_name": str(getattr(model, "name", "")), "layout": layout_of_model(model),
            "sequence_text": text_of(sequence) or "", "sequence_file": file_of(sequence),
            "sequence_name": str(getattr(sequence, "name", "") or ""),
            "solver_settings": _solver_settings(sequence), "n_steps": _n_steps(sequence),
            "setup": setup_text(model, sequence)}


class McapSink:
    """Records the rig's messages of every step into a rosbag2 MCAP (see the module docstring).

    Args:
        path: the bag directory (``bag_dir=True``, default) or the ``.mcap`` file.
        model: the SuspensionModel (topic set, wheel size, ``model.yaml`` attachment).
        sequence: the sequence object or its YAML text (``sequence.yaml``, sha256, step count).
        subject: instead of ``model`` and ``sequence``, their :func:`recording_subject`.
        n_steps: number of steps (default: from ``sequence``); sets the recorded QoS depth.
        context: the run's :class:`PublishContext` (default: the current one, else a new one),
            shared with the live publisher so both stamp alike.
        setup: the ``setup`` text (default: :func:`setup_text` of model and sequence).
        flush_every: close the chunk every this many steps (1: lose at most one step on SIGKILL).
        chunk_bytes: also close it when its uncompressed size passes this many bytes.
        flush_interval_s: also close it when the last close is this old (None: by count only);
            with a large ``flush_every``, a SIGKILL loses at most this much of the run, and the
            file has one chunk (and one chunk index in memory) per interval, not per step.
        overwrite: replace an existing bag.
        extra_metadata: more string key/values for the ``virtual_kc`` metadata record.
        meta: the run metadata (:func:`virtual_kc.kc.run_meta.run_meta`) that, with the CSV rows on
            ``status``, determines ``summary.json``; stored as the metadata record
            ``virtual_kc/run_meta`` (key ``json``) so that ``virtual-kc export`` can rebuild it.
            May also be given later with :meth:`set_run_meta`.
        qos: the per-step topics' recorded QoS instead of the one for ``n_steps`` (the live rig's).
    """

    def __init__(self, path: str | Path, *, model: Any = None, sequence: Any = None,
                 bag_dir: bool = True, n_steps: int | None = None,
                 context: PublishContext | None = None, setup: str | None = None,
                 flush_every: int = 1, overwrite: bool = False,
                 extra_metadata: Mapping[str, str] | None = None,
                 meta: Mapping[str, Any] | None = None, qos: Any = None,
                 flush_interval_s: float | None = None, chunk_bytes: int = CHUNK_BYTES,
                 subject: Mapping[str, Any] | None = None) -> None:
        if subject is None:
            if model is None:
                raise TypeError("McapSink needs a model (or its recording_subject)")
            subject = recording_subject(model, sequence)
        self.path = Path(path)
        self.model = model
        self.sequence = sequence
        self._subject = dict(subject)
        self.n_steps = n_steps if n_steps is not None else subject["n_steps"]
        self.context = context or current_context() or PublishContext()
        self.setup = setup if setup is not None else subject["setup"]
        self.flush_every = max(1, int(flush_every))
        self.flush_interval_s = flush_interval_s
        self._last_flush = self._last_write = time.monotonic()
        self.extra_metadata = {str(k): str(v) for k, v in (extra_metadata or {}).items()}
        self._layout = dict(subject["layout"])
        self._qos = {s.name: s.qos if qos is None or s.name == SETUP_TOPIC else qos
                     for s in topic_specs(n_steps=self.n_steps, **self._layout)}
        self._types = {s.name: s.msgtype for s in topic_specs(**self._layout)}
        self._writer = Ros2McapWriter(self.path, bag_dir=bag_dir, overwrite=overwrite,
                                      max_chunk_messages=None, chunk_size=int(chunk_bytes))
        self._meta = dict(meta) if meta is not None else None
        self._meta_written = False
        self._setup_written = False
        self._steps = 0
        self._last_index: int | None = None
        self._since_flush = 0
        self._closed = False
        self._forwarded_topic_sets: dict = {}  # write_forwarded_step: a step's (topic, msgtype) list by number
        self.outcome = "completed"

    @property
    def mcap_path(self) -> Path:
        return self._writer.mcap_path

    @property
    def steps_written(self) -> int:
        return self._steps

    def __enter__(self) -> "McapSink":
        self.open()
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> bool:
        if exc_type is not None:
            self.outcome = exc_type.__name__
        self.close()
        return False

    def open(self) -> None:
        if self._writer.is_open:
            return
        if self._closed:
            raise RuntimeError("McapSink was closed; make a new one")
        self._writer.open()
        try:
            now = time.time_ns()
            sub = self._subject
            files = dict(sub["model_files"])  # model.yaml, and an axle's corners/<file>
            model_text = files.pop(MODEL_ATTACHMENT)
            seq_text = sub["sequence_text"]
            self._writer.attach(MODEL_ATTACHMENT, model_text.encode("utf-8"), "application/yaml",
                                log_time_ns=now)
            for name, text in files.items():  # an axle's corner files (corners/<file>)
                self._writer.attach(name, text.encode("utf-8"), "application/yaml", log_time_ns=now)
            self._writer.attach(SEQUENCE_ATTACHMENT, seq_text.encode("utf-8"), "application/yaml",
                                log_time_ns=now)
            meta = {
                "virtual_kc_version": __version__,
                "frame_id": self.context.frame_id,
                "namespace": self.context.namespace,
                "units": "SI (m, rad, N, N*m), REP-103",
                "stamp": "t0 + index * stamp_period_ns (t0 = first stamp of the run)",
                "stamp_period_ns": str(self.context.clock.period_ns),
                "n_steps": "" if self.n_steps is None else str(self.n_steps),
                "model_file": sub["model_file"],
                "model_name": sub["model_name"],
                "model_sha256": _sha256(model_text),
                "sequence_file": sub["sequence_file"],
                "sequence_name": sub["sequence_name"],
                "sequence_sha256": _sha256(seq_text),
                "solver_settings": sub["solver_settings"],
                "recording_start_ns": str(now),
                "recording_start": datetime.fromtimestamp(now / 1e9, timezone.utc).isoformat(),
            }
            meta.update(self.extra_metadata)
            self._writer.add_metadata(METADATA_NAME, meta)
            self._write_run_meta()
        except BaseException:
            self._writer.close()
            self._closed = True
            raise

    def set_run_meta(self, meta: Mapping[str, Any]) -> None:
        """Store the run metadata (see ``meta`` above); written at once if the sink is open."""
        if self._meta_written:
            raise RuntimeError("the run metadata was already written")
        self._meta = dict(meta)
        if self._writer.is_open:
            self._write_run_meta()

    def _write_run_meta(self) -> None:
        if self._meta is None or self._meta_written:
            return
        self._meta_written = True
        self._writer.add_metadata(RUN_META_NAME, {
            "json": json.dumps(self._meta, sort_keys=True, allow_nan=False)})

    def _write_setup(self) -> None:
        if self._setup_written:
            return
        self._setup_written = True
        self._writer.write(self.context.topic(SETUP_TOPIC), setup_message(self.setup),
                           self.context.clock.t0_ns, self._qos[SETUP_TOPIC])

    def write(self, step: Any) -> None:
        if not self._writer.is_open:
            raise RuntimeError("McapSink is not open")
        data = self.context.serialized_for(step, n_steps=self.n_steps, **self._layout)
        self.write_serialized_step(int(step.index), self.context.clock.stamp_ns(int(step.index)), data)

    def write_serialized_step(self, index: int, stamp_ns: int, data, t0_ns: int | None = None) -> None:
        """Record one step given as its serialized messages (``data``: ``[(relative_topic,
        msgtype, cdr_bytes), ...]``, what ``PublishContext.serialized_for`` gives), stamped
        ``stamp_ns``. ``t0_ns``: the run clock's start, for a sink whose context is a copy of the
        run's (:class:`ForwardingMcapSink`): the latched ``setup`` is logged at it."""
        if not self._writer.is_open:
            raise RuntimeError("McapSink is not open")
        if t0_ns is not None and not self.context.clock.started:
            self.context.clock = StepClock(self.context.clock.period_ns, t0_ns)
        topic, qos = self.context.topic, self._qos
        with hold_signals():  # a step is recorded completely or not at all
            self._write_setup()
            self._writer.write_serialized_many(
                [(topic(rel), msgtype, cdr, qos[rel]) for rel, msgtype, cdr in data], stamp_ns)
            self._steps += 1
            self._last_index = int(index)
            self._since_flush += 1
            now = time.monotonic()
            # by count; or by time: the last close is flush_interval_s old, or this step came that
            # long after the one before (a slow or paced run: every step at once)
            if self._since_flush >= self.flush_every or (
                    self.flush_interval_s is not None
                    and (now - self._last_flush >= self.flush_interval_s
                         or now - self._last_write >= self.flush_interval_s)):
                self._writer.flush()
                self._since_flush = 0
                self._last_flush = time.monotonic()
            self._last_write = now

    def register_topics(self, extra=()) -> None:
        """Write every topic's Schema and Channel now instead of with its first message (the live
        rig: before the first command, off its latency). ``extra``: more ``(relative_topic,
        msgtype, qos)``."""
        with hold_signals():
            for rel, msgtype in self._types.items():
                self._writer.add_topic(self.context.topic(rel), msgtype, self._qos[rel])
            for rel, msgtype, qos in extra:
                self._writer.add_topic(self.context.topic(rel), msgtype, qos)

    def write_serialized(self, relative_topic: str, msgtype: str, data: bytes, stamp_ns: int,
                         qos: Any = None) -> None:
        """Record one message outside the step stream (CDR bytes): the live rig's commands
        (``qos``: the subscription's) and the ``status`` of a command it rejected."""
        if not self._writer.is_open:
            raise RuntimeError("McapSink is not open")
        with hold_signals():
            self._write_setup()
            self._writer.write_serialized(self.context.topic(relative_topic), msgtype, data,
                                          int(stamp_ns), qos or self._qos.get(relative_topic))

    def write_forwarded_step(self, t0_ns: int, index: int, stamp_ns: int, number: int, topics, cdrs) -> None:
        """A step a :class:`ForwardingMcapSink` sent: its messages' bytes ``cdrs``, whose
        ``(relative_topic, msgtype)`` list ``topics`` comes once, with the first step that has it
        (``None`` after that: the list numbered ``number`` before)."""
        if topics is not None:
            self._forwarded_topic_sets[number] = topics
        self.write_serialized_step(index, stamp_ns, [(rel, msgtype, cdr) for (rel, msgtype), cdr
                                                     in zip(self._forwarded_topic_sets[number], cdrs)], t0_ns)

    def flush(self) -> None:
        """Close the open chunk and hand it to the OS now."""
        if self._writer.is_open:
            with hold_signals():
                self._writer.flush()
                self._since_flush = 0
                self._last_flush = time.monotonic()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write another metadata record now (e.g. what the run pipeline knows at its end)."""
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def close(self) -> None:
        """Finish the file (setup if no step came, run record, summary, metadata.yaml). Idempotent."""
        if self._closed:
            return
        self._closed = True
        if not self._writer.is_open:
            self._writer.close()
            return
        exc = sys.exc_info()[1]  # close() in a finally: the exception that ends the run
        if exc is not None and self.outcome == "completed":
            self.outcome = type(exc).__name__
        try:
            self._write_setup()
            now = time.time_ns()
            self._writer.add_metadata(RUN_METADATA_NAME, {
                "steps_written": str(self._steps),
                "last_index": "" if self._last_index is None else str(self._last_index),
                "outcome": self.outcome,
                "recording_end_ns": str(now),
            })
        finally:
            self._writer.close()


def make_mcap_sink(run_dir: str | Path, model: Any = None, sequence: Any = None, **kwargs: Any) -> McapSink:
    """The run pipeline's MCAP sink: a bag directory ``<run_dir>/bag/`` (see module docstring).

    The chunk is closed every :data:`RUN_FLUSH_S` (unless ``flush_every`` is given). Uses the
    current :class:`PublishContext` (set by the rig) so that the recording has the rig's topic
    names and stamps; without one (``virtual-kc run``) the default namespace
    ``/virtual_kc`` and a 1 ms step period. ``kwargs`` go to :class:`McapSink`.
    """
    kwargs.setdefault("overwrite", True)
    if "flush_every" not in kwargs:  # by time: see the module docstring, "Crash safety"
        kwargs["flush_every"] = 1 << 62
        kwargs.setdefault("flush_interval_s", RUN_FLUSH_S)
    return McapSink(Path(run_dir) / BAG_DIRNAME, model=model, sequence=sequence, **kwargs)


# ------------------------------------------------------------------------------------------------
# the recorder in a side process, fed the bytes the publisher made
# ------------------------------------------------------------------------------------------------
def _context_spec(context: PublishContext) -> dict:
    """What a copy of ``context`` in another process needs to record alike: the topic names,
    the frame and the clock's period (its start comes with the steps)."""
    return {"namespace": context.namespace, "frame_id": context.frame_id,
            "topic_names": dict(context.topic_names), "period_ns": int(context.clock.period_ns)}


def make_forwarded_mcap_sink(run_dir: str | Path, *, context_spec: Mapping[str, Any], **kwargs: Any) -> McapSink:
    """The side process's half of :class:`ForwardingMcapSink`: :func:`make_mcap_sink` with a
    context rebuilt from ``context_spec`` (:func:`_context_spec`)."""
    spec = dict(context_spec)
    ctx = PublishContext(namespace=spec["namespace"], frame_id=spec["frame_id"],
                         clock=StepClock(spec["period_ns"]), topic_names=dict(spec["topic_names"]))
    return make_mcap_sink(run_dir, context=ctx, **kwargs)


class ForwardingMcapSink:
    """The recorder of a run whose publisher serializes every message already (the ``rig``, the
    live rig), running in a :class:`~virtual_kc.sinks.side_process.SideProcess`: each step's
    messages are serialized here once (``PublishContext.serialized_for``, shared with the
    publisher) and their bytes sent to the :class:`McapSink` there, which writes and compresses
    the chunks. The file is the one an in-process :func:`make_mcap_sink` writes (the same
    messages, stamps, QoS, metadata and attachments), off this process's critical path.

    Its requests are lazy (``SideProcess.sink(lazy=True)``): a step's bytes, or a message
    outside the step stream (e.g. a live command), wait here and go to the side process together,
    16 requests or at most 20 ms of them (``SideProcess.BATCH_REQUESTS``, ``BATCH_S``): waking the
    side process costs more than the pickling. A SIGKILL of this process thus loses at most the
    last ``BATCH_S`` of steps from the file (the side process finishes the file with everything
    it got); the in-process recorder loses the ``flush_interval_s`` of its open chunk and leaves
    the file unfinished.

    Use :func:`forwarding_mcap_sink` to make one. The methods the run and the live rig call on a
    recorder (``write``, ``write_serialized``, ``register_topics``, ``flush``, the context
    protocol, ``close``) are forwarded in order; an error there is raised here at the next call."""

    def __init__(self, remote, *, context: PublishContext, n_steps: int | None, layout: Mapping):
        self._remote = remote
        self.context = context
        self.n_steps = n_steps
        self._layout = dict(layout)
        self._open = False
        self.steps_written = 0
        self._topic_sets: dict = {}  # a step's (topic, msgtype) list -> its number (sent once)

    def __enter__(self) -> "ForwardingMcapSink":
        self.open()
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> bool:
        if self._open:
            self._open = False
            self._remote.__exit__(exc_type, exc, tb)  # after the requests still waiting
            self.steps_written = getattr(self._remote, "steps_written", self.steps_written)
        return False

    def open(self) -> None:
        if not self._open:
            self._remote.__enter__()
            self._open = True

    def close(self) -> None:
        self.__exit__(*sys.exc_info())

    def write(self, step: Any) -> None:
        if not self._open:
            raise RuntimeError("ForwardingMcapSink is not open")
        index = int(step.index)
        data = self.context.serialized_for(step, n_steps=self.n_steps, **self._layout)
        topics = tuple([(rel, msgtype) for rel, msgtype, _ in data])
        number = self._topic_sets.get(topics)
        new = None
        if number is None:  # a new set of topics (the first step; the live rig's geometry every
            number = self._topic_sets[topics] = len(self._topic_sets)  # few steps): sent once
            new = topics
        stamp_ns = self.context.clock.stamp_ns(index)
        self._remote.call("write_forwarded_step", self.context.clock.t0_ns, index, stamp_ns, number, new,
                          [cdr for _, _, cdr in data])
        self.steps_written += 1

    def write_serialized(self, relative_topic: str, msgtype: str, data: bytes, stamp_ns: int,
                         qos: Any = None) -> None:
        self._remote.call("write_serialized", relative_topic, msgtype, bytes(data), int(stamp_ns), qos)

    def register_topics(self, extra=()) -> None:
        self._remote.call("register_topics", list(extra), lazy=False)

    def flush(self) -> None:
        self._remote.call("flush", lazy=False)  # now, after what waits


def forwarding_mcap_sink(side, run_dir: str | Path, *, model: Any, sequence: Any = None,
                         context: PublishContext, n_steps: int | None = None, **kwargs: Any) -> ForwardingMcapSink:
    """A :class:`ForwardingMcapSink` whose :class:`McapSink` (:func:`make_mcap_sink` of
    ``run_dir``, ``kwargs``) lives in ``side``. ``context``: the run's, shared with its
    publisher; ``n_steps``: as the publisher's (the two share each step's bytes)."""
    subject = recording_subject(model, sequence)
    n = n_steps if n_steps is not None else subject["n_steps"]
    remote = side.sink("virtual_kc.sinks.mcap_sink:make_forwarded_mcap_sink", run_dir=Path(run_dir),
                       subject=subject, context_spec=_context_spec(context), n_steps=n,
                       result_attributes=("steps_written",), lazy=True, **kwargs)
    return ForwardingMcapSink(remote, context=context, n_steps=n, layout=subject["layout"])
