"""Live ROS 2 publisher sink: publishes :func:`~virtual_kc.sinks.ros_messages.step_messages`.

A thin sink over the StepRecord stream (docs/CONTRACT.md): ``open()`` creates one publisher per
topic (names relative to the node's namespace, so ``--ros-args -r __ns:=/front_left`` and topic
remaps apply), optionally waits for subscribers, and publishes the latched ``setup`` message;
``write(step)`` publishes the step (paced by ``rate``); ``close()`` waits (bounded) until every
reliable subscriber acknowledged everything, so a short run does not end before its messages
arrive. Publishing needs no spinning, so ``write`` works from the thread that runs the sequence.
"""
from __future__ import annotations

import time
from typing import Any, Sequence

from virtual_kc.sinks.ros_messages import (
    FRAME_ID, SETUP_TOPIC, STATUS_TOPIC, PublishContext, StepClock, current_context,
    hold_signals, layout_of_model, setup_message, topic_specs,
)

__all__ = ["RosPublisherSink", "SubscriberWaitTimeout"]


class SubscriberWaitTimeout(TimeoutError):
    """``wait_for_subscribers`` subscribers did not appear within ``wait_timeout_s``."""


class RosPublisherSink:
    """Publishes every step on the rig's topics.

    Args:
        node: an rclpy Node (its namespace prefixes the topics).
        model: the SuspensionModel (gives bushing and rod names and the wheel size); or pass
            ``bushing_names`` / ``rod_names`` explicitly.
        n_steps: the run's number of steps (QoS depth and ``progress``); None = unknown.
        setup: the ``setup`` YAML text (:func:`~virtual_kc.sinks.ros_messages.setup_text`).
        rate: publish at most ``rate`` steps per second (None/0: as fast as they come).
        wait_for_subscribers: in ``open()``, wait until this many subscribers are matched on
            ``status``, then until the matches on all topics settle (0.3 s without change).
        wait_timeout_s: give up waiting after this long (None: wait forever) with
            :class:`SubscriberWaitTimeout`.
        context: the run's :class:`PublishContext` (shared with the MCAP recorder); default:
            the current one, else a new one with a clock of period ``1/rate``.
        ack_timeout_s: ``close()`` waits at most this long for acknowledgements.
        keep_publishers: ``close()`` keeps the publishers (``--hold``: the transient-local
            history stays available to late subscribers); ``destroy()`` removes them.
    """

    def __init__(self, node: Any, *, model: Any = None, bushing_names: Sequence[str] | None = None,
                 rod_names: Sequence[str] | None = None, n_steps: int | None = None,
                 setup: str | None = None, rate: float | None = None,
                 wait_for_subscribers: int = 0, wait_timeout_s: float | None = None,
                 context: PublishContext | None = None, frame_id: str | None = None,
                 ack_timeout_s: float = 5.0, keep_publishers: bool = False) -> None:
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
        self._pubs: dict[str, Any] = {}
        self._open = False
        self._closed = False
        self._pace0: tuple[float, int] | None = None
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
            pub = self.node.create_publisher(get_message(spec.msgtype), spec.name,
                                             spec.qos.to_rclpy())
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

    def wait_for(self, n: int, timeout_s: float | None = None, settle_s: float = 0.3) -> None:
        """Block until ``n`` subscribers are matched on ``status`` and the matches settled."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        status = self._pubs[STATUS_TOPIC]
        while status.get_subscription_count() < n:
            if deadline is not None and time.monotonic() > deadline:
                raise SubscriberWaitTimeout(
                    f"{n} subscriber(s) on {status.topic_name} not seen within {timeout_s:g} s")
            time.sleep(0.02)
        counts = None
        stable_since = time.monotonic()
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            now = [p.get_subscription_count() for p in self._pubs.values()]
            if now != counts:
                counts, stable_since = now, time.monotonic()
            elif time.monotonic() - stable_since >= settle_s:
                break
            time.sleep(0.02)

    def write(self, step: Any) -> None:
        if not self._open:
            raise RuntimeError("RosPublisherSink is not open")
        index = int(step.index)
        if self.rate is not None and self._pace0 is None:
            self._pace0 = (time.monotonic(), index)
        data = self.context.serialized_for(step, n_steps=self.n_steps, **self._layout)
        with hold_signals():  # every topic gets the step, or none does
            for rel, _msgtype, cdr in data:
                self._pubs[rel].publish(cdr)  # rclpy publishes bytes as a serialized message
            self.published_steps += 1
        # Pacing after publishing: step i goes out as soon as it is solved, then the sink waits
        # until step i+1 is due. A Ctrl-C during the wait thus finds step i published (and in the
        # sinks before this one), not half-distributed.
        if self.rate is not None and (self.n_steps is None or index + 1 < self.n_steps):
            t0, i0 = self._pace0
            delay = t0 + (index + 1 - i0) / self.rate - time.monotonic()
            if delay > 0:
                time.sleep(delay)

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
