"""Live ROS 2 publisher sink: publishes :func:`~virtual_kc.sinks.ros_messages.step_messages`.

A thin sink over the StepRecord stream (docs/CONTRACT.md): ``open()`` creates one publisher per
topic (names relative to the node's namespace, so ``--ros-args -r __ns:=/front_left`` and topic
remaps apply), optionally waits for subscribers, and publishes the latched ``setup`` message;
``write(step)`` publishes the step (paced by ``rate``); ``close()`` waits (bounded) until every
reliable subscriber acknowledged everything, so a short run does not end before its messages
arrive. Publishing needs no spinning, so ``write`` works from the thread that runs the sequence.
"""
from __future__ import annotations

import threading
import time
from typing import Any, Sequence

from virtual_kc.sinks.ros_messages import PublishContext, current_context, hold_signals, layout_of_model
from virtual_kc.sinks.ros_setup import setup_message
from virtual_kc.sinks.ros_topics import FRAME_ID, SETUP_TOPIC, StepClock, topic_specs

__all__ = ["RosPublisherSink", "SubscriberWaitTimeout", "subscribing_nodes"]


def _subscriptions(node: Any, topic: str, exclude: tuple[str, str] | None = None) -> list:
    """The graph's subscriptions on ``topic`` (``TopicEndpointInfo``), without ``exclude``'s
    (a ``(namespace, name)`` node)."""
    infos = node.get_subscriptions_info_by_topic(topic)
    return [i for i in infos if exclude is None or (i.node_namespace, i.node_name) != exclude]


def subscribing_nodes(node: Any, topics: Sequence[str],
                      exclude: tuple[str, str] | None = None) -> set:
    """The distinct nodes that subscribe to any of ``topics`` (resolved names), as seen in the
    ROS graph by ``node``: one key ``(namespace, name, participant)`` per node, so a node that
    subscribes to several of the topics counts once, and two processes that run nodes of the
    same name count twice. ``participant`` is the DDS participant's GUID prefix (the first 12
    bytes of the endpoint GID, RTPS); readers of plain DDS programs, whose node name is unknown,
    count once per participant. ``exclude``: a ``(namespace, name)`` node not to count (the
    rig's own)."""
    out = set()
    for topic in topics:
        for info in _subscriptions(node, topic, exclude):
            out.add((info.node_namespace, info.node_name, bytes(info.endpoint_gid[:12])))
    return out


class SubscriberWaitTimeout(TimeoutError):
    """``wait_for_subscribers`` subscribers did not appear within ``wait_timeout_s``."""


class RosPublisherSink:
    """Publishes every step on the rig's topics.

    Args:
        node: an rclpy Node (its namespace prefixes the topics).
        model: the SuspensionModel (gives bushing and rod names and the wheel size); or pass
            ``bushing_names`` / ``rod_names`` explicitly.
        n_steps: the run's number of steps (QoS depth and ``progress``); None = unknown.
        setup: the ``setup`` YAML text (:func:`~virtual_kc.sinks.ros_setup.setup_text`).
        rate: publish at most ``rate`` steps per second (None/0: as fast as they come).
        wait_for_subscribers: in ``open()``, wait until this many distinct subscribing nodes
            (:func:`subscribing_nodes`) are on any of the rig's topics, then until the matches on
            all topics settle (0.3 s without change).
        wait_timeout_s: give up waiting after this long (None: wait forever) with
            :class:`SubscriberWaitTimeout`.
        context: the run's :class:`PublishContext` (shared with the MCAP recorder); default:
            the current one, else a new one with a clock of period ``1/rate``.
        ack_timeout_s: ``close()`` waits at most this long for acknowledgements.
        keep_publishers: ``close()`` keeps the publishers (``--hold``: the transient-local
            history stays available to late subscribers); ``destroy()`` removes them.
        qos: the per-step topics' QoS instead of the one for ``n_steps`` (the live rig's).
        first: relative topics published first in each step, in this order (the live rig: the
            pose and the channels a bench waits for, before the rest).
    """

    def __init__(self, node: Any, *, model: Any = None, bushing_names: Sequence[str] | None = None,
                 rod_names: Sequence[str] | None = None, n_steps: int | None = None,
                 setup: str | None = None, rate: float | None = None,
                 wait_for_subscribers: int = 0, wait_timeout_s: float | None = None,
                 context: PublishContext | None = None, frame_id: str | None = None,
                 ack_timeout_s: float = 5.0, keep_publishers: bool = False,
                 qos: Any = None, first: Sequence[str] = ()) -> None:
        self.node = node
        layout = layout_of_model(model) if model is not None else {}
        if bushing_names is not None:
            layout["bushing_names"] = list(bushing_names)
        if rod_names is not None:
            layout["rod_names"] = list(rod_names)
        layout.setdefault("bushing_names", [])
        layout.setdefault("rod_names", [])
        self._layout = layout
        self.n_steps = n_steps
        self.setup = setup
        self.rate = float(rate) if rate else None
        if self.rate is not None and self.rate <= 0:
            raise ValueError(f"rate must be > 0 Hz, got {rate}")
        self.wait_for_subscribers = int(wait_for_subscribers or 0)
        self.wait_timeout_s = wait_timeout_s
        ctx = context or current_context()
        if ctx is None:
            ctx = PublishContext(namespace=node.get_namespace(), frame_id=frame_id or FRAME_ID,
                                 clock=StepClock.for_rate(self.rate))
        self.context = ctx
        self.frame_id = frame_id or ctx.frame_id
        self.ack_timeout_s = ack_timeout_s
        self.keep_publishers = keep_publishers
        self.qos = qos
        if not set(first) <= {"wheel/pose", "wheel/channels"}:
            raise ValueError(f"first: wheel/pose and/or wheel/channels, got {list(first)}")
        wheels = (self._layout or {}).get("axle_wheels") or ()
        if wheels:  # an axle: every wheel's own topics of that kind
            first = [f"{w}/{rel}" for rel in first for w in wheels]
        self._first = {rel: k for k, rel in enumerate(first)}
        self._first_set = frozenset(first)
        self._early_index = None  # the step whose first topics write_first published
        self._early_sent = (None, frozenset())  # (step index, the first topics publish_early published)
        self._pubs: dict[str, Any] = {}
        self._open = False
        self._closed = False
        self._pace0: tuple[float, int] | None = None
        self._last_published: tuple[float, int] | None = None
        self._pace_lock = threading.Lock()
        self._repaced = threading.Event()
        self.published_steps = 0

    # -- lifecycle ------------------------------------------------------------------------------
    def __enter__(self) -> "RosPublisherSink":
        self.open()
        return self

    def __exit__(self, *exc: object) -> bool:
        self.close()
        return False

    @property
    def publishers(self) -> dict:
        """Relative topic name -> rclpy Publisher."""
        return dict(self._pubs)

    def topic_names(self) -> dict:
        """Relative topic name -> resolved name (after namespace and remapping)."""
        return {rel: pub.topic_name for rel, pub in self._pubs.items()}

    def open(self) -> None:
        if self._open:
            return
        if self._closed:
            raise RuntimeError("RosPublisherSink was closed; make a new one")
        from virtual_kc.sinks.msgdefs import get_message

        for spec in topic_specs(n_steps=self.n_steps, **self._layout):
            qos = spec.qos if self.qos is None or spec.name == SETUP_TOPIC else self.qos
            pub = self.node.create_publisher(get_message(spec.msgtype), spec.name,
                                             qos.to_rclpy())
            self._pubs[spec.name] = pub
            self.context.topic_names[spec.name] = pub.topic_name
        self._open = True
        try:
            if self.wait_for_subscribers > 0:
                self.wait_for(self.wait_for_subscribers, self.wait_timeout_s)
            if self.setup is not None:
                self._pubs[SETUP_TOPIC].publish(setup_message(self.setup))
        except BaseException:
            self.close()
            raise

    def wait_for(self, n: int, timeout_s: float | None = None, settle_s: float = 1.0) -> None:
        """Block until ``n`` distinct nodes subscribe to any of the rig's topics (one
        ``ros2 topic echo`` of any topic counts as one), then until every subscription the
        graph shows is matched and the matches settled (``settle_s`` without change, at most
        3 s). The rig's own node is not counted."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        pubs = list(self._pubs.values())
        names = [p.topic_name for p in pubs]
        me = (self.node.get_namespace(), self.node.get_name())
        while len(subscribing_nodes(self.node, names, exclude=me)) < n:
            if deadline is not None and time.monotonic() > deadline:
                raise SubscriberWaitTimeout(
                    f"{n} subscribing node(s) on the topics under {self.context.namespace} not "
                    f"seen within {timeout_s:g} s")
            time.sleep(0.02)
        counts = None
        stable_since = time.monotonic()
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            # matched (publisher side) and seen (graph) subscriptions per topic
            now = [(p.get_subscription_count(), len(_subscriptions(self.node, p.topic_name, me)))
                   for p in pubs]
            if now != counts:
                counts, stable_since = now, time.monotonic()
            elif (time.monotonic() - stable_since >= settle_s
                  and all(matched >= seen for matched, seen in now)):
                break
            time.sleep(0.02)

    def write(self, step: Any) -> None:
        if not self._open:
            raise RuntimeError("RosPublisherSink is not open")
        index = int(step.index)
        with self._pace_lock:
            if self.rate is not None and self._pace0 is None:
                self._pace0 = (time.monotonic(), index)
        with hold_signals():  # every topic gets the step, or none does
            sent = ()
            if self._first:  # these before the rest of the step is even made
                if self._early_index != index:
                    self.write_first(step)
                self._early_index = None
                sent = self._first_set
            for rel, _msgtype, cdr in self.context.serialized_for(step, n_steps=self.n_steps, **self._layout):
                if rel not in sent:
                    self._pubs[rel].publish(cdr)  # rclpy publishes bytes as a serialized message
            self.published_steps += 1
            self._last_published = (time.monotonic(), index)
        # Pacing after publishing: step i goes out as soon as it is solved, then the sink waits
        # until step i+1 is due. A Ctrl-C during the wait thus finds step i published (and in the
        # sinks before this one), not half-distributed.
        if self.n_steps is None or index + 1 < self.n_steps:
            self._wait_until_due(index + 1)

    def set_rate(self, rate: float | None) -> None:
        """Publish the steps still to come at most ``rate`` steps per second (None or 0: as fast
        as they come), counted from the last step published; a wait for the next step is cut
        short. The step stamps keep the period the run started with (the run's StepClock), so
        a stamp still identifies its step. Thread-safe (the rig calls it from its ``rate``
        parameter's callback)."""
        rate = float(rate) if rate else None
        if rate is not None and not (rate > 0 and rate < float("inf")):
            raise ValueError(f"rate must be > 0 Hz, got {rate}")
        with self._pace_lock:
            self.rate = rate
            self._pace0 = self._last_published if rate is not None else None
            self._repaced.set()

    def _wait_until_due(self, index: int) -> None:
        """Sleep until step ``index`` is due at the current rate; :meth:`set_rate` wakes it."""
        while True:
            with self._pace_lock:
                if self.rate is None or self._pace0 is None:
                    return
                t0, i0 = self._pace0
                delay = t0 + (index - i0) / self.rate - time.monotonic()
                self._repaced.clear()
            if delay <= 0 or not self._repaced.wait(delay):
                return

    def publish_early(self, index: int, serialized) -> None:
        """Publish ``[(relative_topic, msgtype, cdr), ...]`` of ``first`` topics for step
        ``index`` before its record exists (the live rig: the wheel poses, as soon as the
        command's equilibrium is found and checked,
        :meth:`~virtual_kc.sinks.ros_messages.PublishContext.serialized_poses`); the
        ``write_first`` and ``write`` of that index do not publish them again."""
        if not self._open:
            raise RuntimeError("RosPublisherSink is not open")
        rels = [rel for rel, _, _ in serialized]
        if not set(rels) <= self._first_set:
            raise ValueError(f"publish_early: only the first topics {sorted(self._first_set)}, got {rels}")
        with hold_signals():
            for rel, _msgtype, cdr in serialized:
                self._pubs[rel].publish(cdr)
            index = int(index)
            done = self._early_sent[1] if self._early_sent[0] == index else frozenset()
            self._early_sent = (index, done | frozenset(rels))

    def write_first(self, step: Any) -> None:
        """Publish the ``first`` topics of ``step`` now (those :meth:`publish_early` has not);
        the next ``write`` of the same step index publishes the rest (the live rig: the pose and
        channels go out before the record is complete; ``wheel/pose`` and ``wheel/channels`` do
        not depend on what is added)."""
        if not self._open:
            raise RuntimeError("RosPublisherSink is not open")
        index = int(step.index)
        sent = self._early_sent[1] if self._early_sent[0] == index else frozenset()
        todo = self._first_set - sent
        early = self.context.serialized_for(step, only=todo, n_steps=self.n_steps,
                                            **self._layout) if todo else []
        early.sort(key=lambda d: self._first[d[0]])
        with hold_signals():
            for rel, _msgtype, cdr in early:
                self._pubs[rel].publish(cdr)
            self._early_index = index

    def publish_serialized(self, relative_topic: str, data: bytes) -> None:
        """Publish one message outside the step stream (CDR bytes) on one of the rig's topics:
        the live rig's ``status`` for a command it rejected."""
        if not self._open:
            raise RuntimeError("RosPublisherSink is not open")
        self._pubs[relative_topic].publish(data)

    def wait_for_acks(self, timeout_s: float | None = None) -> bool:
        """Wait until every subscriber acknowledged everything (True) or the time is up."""
        from rclpy.duration import Duration

        timeout_s = self.ack_timeout_s if timeout_s is None else timeout_s
        end = time.monotonic() + max(0.0, timeout_s)
        ok = True
        for pub in self._pubs.values():
            left = max(0.0, end - time.monotonic())
            try:
                ok = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
            except Exception:  # noqa: BLE001 - context already shut down: nothing to wait for
                return False
        return ok

    def close(self) -> None:
        """Wait (bounded) for acknowledgements; destroy the publishers unless kept. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if not self._open:
            return
        self._open = False
        try:
            if self.ack_timeout_s > 0:
                self.wait_for_acks()
        finally:
            if not self.keep_publishers:
                self.destroy()

    def destroy(self) -> None:
        """Destroy the publishers (after ``close()`` with ``keep_publishers``)."""
        pubs, self._pubs = self._pubs, {}
        for pub in pubs.values():
            try:
                self.node.destroy_publisher(pub)
            except Exception:  # noqa: BLE001 - node or context already gone
                pass
