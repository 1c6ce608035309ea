"""A lean single-node executor for the graph's node processes.

rclpy's SingleThreadedExecutor rebuilds its wait set in Python on every wait
(an ExitStack of handles, callback-group checks, a Task and a coroutine per
callback): measured here at ~300 µs of CPU per message event, more than most
of our stages compute. On a 2-core machine running a lockstep graph of six
processes that plumbing, not the control, set the real-time factor.

:class:`LeanExecutor` serves one node with the same rcl wait set (``rclpy``'s
``_rclpy.WaitSet``) and calls the callbacks directly:

* subscriptions (plain or ``raw``, with or without message info), in the
  order rcl reports them ready, every ready one per wait;
* timers (any clock, sim time included: rcl wakes the wait on a clock jump);
* services (the parameter services, so ``ros2 param set`` and the mode
  switch's remote parameters work as with the stock executor);
* QoS events a node asked for (message lost, matched, deadline, liveliness:
  the recorder counts DDS-reported losses with them).

What it does not serve, by design: service clients, coroutine callbacks
(they need rclpy's tasks and futures), guard conditions and waitables other
than QoS event handlers, and the incompatible-QoS / incompatible-type events
(rclpy adds a handler for them to every publisher and subscription; its only
action is a log line, and serving them would put two more entities per
endpoint in every wait). A node with clients, an ``async`` callback or extra
waitables is refused at :meth:`add_node`, so
:func:`~tablis_teleop.nodes.base.run_node` falls back to the stock executor
for it. Callbacks run in one thread, as with SingleThreadedExecutor, and an
exception raised in one propagates out of :meth:`spin` unchanged.

Batching (``batch_period_s`` > 0, for nodes that only collect, like the
recorder): after serving a wake-up the executor sleeps out the rest of the
period and then drains every ready subscription, so one wait set rebuild
(which costs a few µs per entity, ~40 entities for the recorder) serves
several messages. Control nodes keep 0: every message is served at once.

Shutdown: the context's SIGINT/SIGTERM guard condition is in every wait; when
the context is no longer ok :meth:`spin` raises ExternalShutdownException, as
the stock executor does.
"""

from __future__ import annotations

import inspect
import time

from rclpy.event_handler import EventHandler, QoSPublisherEventType, QoSSubscriptionEventType
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.subscription import Subscription

WAIT_TIMEOUT_S = 0.1  # re-check the context at least every 0.1 s
# rclpy's default handlers on every endpoint: a log line only (module doc).
_UNSERVED_EVENTS = (
    QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_INCOMPATIBLE_QOS,
    QoSSubscriptionEventType.RCL_SUBSCRIPTION_INCOMPATIBLE_TYPE,
    QoSPublisherEventType.RCL_PUBLISHER_OFFERED_INCOMPATIBLE_QOS,
    QoSPublisherEventType.RCL_PUBLISHER_INCOMPATIBLE_TYPE,
)


class UnsupportedNode(ValueError):
    """The node has entities this executor does not serve (clients, waitables)."""


class LeanExecutor:
    """Spins exactly one node; see the module docstring."""

    def __init__(self, batch_period_s: float = 0.0) -> None:
        if not batch_period_s >= 0.0:
            raise ValueError(f"batch_period_s must be >= 0, got {batch_period_s}")
        self.batch_period_s = float(batch_period_s)
        self._node: Node | None = None
        self._sigint: SignalHandlerGuardCondition | None = None
        self._shape: tuple[int, int, int, int] = (-1, -1, -1, -1)
        self._wait_set = None
        self._entities: tuple[list, list, list, list] | None = None

    def add_node(self, node: Node) -> None:
        """Serve ``node``; raises UnsupportedNode when it has clients or waitables."""
        if node is self._node:
            return  # rclpy's ``node.executor = self`` (below) calls back here
        if any(True for _ in node.clients):
            raise UnsupportedNode(f"{node.get_name()}: has service clients")
        extra = [w for w in node.waitables if not isinstance(w, EventHandler)]
        if extra:
            raise UnsupportedNode(f"{node.get_name()}: has waitables {extra!r}")
        entities = [*node.subscriptions, *node.timers, *node.services]
        if any(inspect.iscoroutinefunction(e.callback) for e in entities):
            raise UnsupportedNode(f"{node.get_name()}: has coroutine callbacks")
        self._node = node
        self._sigint = SignalHandlerGuardCondition(node.context)
        self._entities = None
        # As the node's executor, rclpy calls wake() whenever an entity is created or
        # destroyed: the entity lists are rebuilt then, not on every wait.
        node.executor = self

    def remove_node(self, node: Node) -> None:
        """Stop serving ``node`` (rclpy calls this when the node moves to another executor)."""
        if node is self._node:
            self._node = None
            self._entities = None

    def wake(self) -> None:
        """An entity of the node was created or destroyed: rebuild the lists at the next wait."""
        self._entities = None

    def spin(self) -> None:
        """Serve callbacks until the context shuts down."""
        node = self._node
        if node is None:
            raise RuntimeError("LeanExecutor.spin: no node added")
        context = node.context
        batch_s = self.batch_period_s
        while context.ok():
            self.spin_once(WAIT_TIMEOUT_S)
            if batch_s:
                time.sleep(batch_s)
        raise ExternalShutdownException()

    def spin_once(self, timeout_sec: float) -> None:
        """Wait up to ``timeout_sec`` and run every callback that became ready.

        The argument is rclpy's executors' (``Executor.spin_once(timeout_sec=...)``),
        so a caller may hold either kind.
        """
        node = self._node
        if node is None:
            raise RuntimeError("LeanExecutor.spin_once: no node added")
        if self._entities is None:
            self._entities = self._collect(node)
        subs, timers, services, events = self._entities
        ws = self._wait_set
        ws.clear_entities()
        for sub in subs:
            ws.add_subscription(sub.handle)
        for timer in timers:
            ws.add_timer(timer.handle)
        for srv in services:
            ws.add_service(srv.handle)
        for event in events:
            event.add_to_wait_set(ws)
        ws.add_guard_condition(self._sigint.handle)
        ws.wait(round(timeout_sec * 1e9))
        if not node.context.ok():
            raise ExternalShutdownException()
        if timers:
            ready = ws.get_ready_entities("timer")
            for timer in timers:
                if timer.handle.pointer in ready and timer.handle.is_timer_ready():
                    timer.handle.call_timer()
                    timer.callback()
        ready = ws.get_ready_entities("subscription")
        if ready:
            drain = self.batch_period_s > 0.0
            for sub in subs:
                if sub.handle.pointer in ready:
                    while self._take(sub) and drain:
                        pass
        for event in events:
            if event.is_ready(ws):
                data = event.take_data()
                if data:
                    event.callback(data)
        if services:
            ready = ws.get_ready_entities("service")
            for srv in services:
                if srv.handle.pointer in ready:
                    request, header = srv.handle.service_take_request(srv.srv_type.Request)
                    if header is not None:
                        srv.send_response(srv.callback(request, srv.srv_type.Response()), header)

    def _collect(self, node: Node) -> tuple[list, list, list, list]:
        """The node's entities to wait on, with a wait set sized for them."""
        subs, timers, services = list(node.subscriptions), list(node.timers), list(node.services)
        events = [
            w
            for w in node.waitables
            if isinstance(w, EventHandler) and w.event_type not in _UNSERVED_EVENTS
        ]
        shape = (len(subs), len(timers), len(services), len(events))
        if shape != self._shape:
            self._wait_set = _rclpy.WaitSet(
                shape[0], 1, shape[1], 0, shape[2], shape[3], node.context.handle
            )
            self._shape = shape
        return subs, timers, services, events

    @staticmethod
    def _take(sub: Subscription) -> bool:
        """Serve one message of ``sub``; False when there was none."""
        taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return False
        if sub._callback_type is Subscription.CallbackType.MessageOnly:
            sub.callback(taken[0])
        else:
            sub.callback(*taken)
        return True

    def shutdown(self) -> None:
        """Release the signal guard condition."""
        if self._sigint is not None:
            self._sigint.destroy()
            self._sigint = None
