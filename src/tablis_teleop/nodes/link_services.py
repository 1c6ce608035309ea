"""Service calls across the link, signed like every other frame (used by link_gateway).

A gateway lists services in two parameters:

* ``serve`` (e.g. on the master host): the gateway offers the service on its
  host; each request is serialized, sent to the peer as a signed frame on the
  reliable link stream, and the caller gets the peer's answer. No answer
  within ``timeout_s`` (link down, peer gateway gone) gives a refusal;
* ``call`` (e.g. on the slave host): a verified request frame from the peer
  is passed to this host's server of that service; its answer goes back the
  same way. No server on this host gives a refusal at once.

A refusal is the service's Response with ``accepted`` False and ``reason``
naming the cause (for types without those fields, the default Response).
Entries are ``"SERVICE pkg/srv/Name"``. Frame payload: a 4-byte request id
(big endian) and the CDR bytes of the request or response; the channels are
``channel_of(SERVICE + "#request")`` and ``channel_of(SERVICE + "#response")``.
A request arrives only once (the reliable stream's replay window is 0), so a
captured ESTOP or SYNC request cannot be played again.
"""

from __future__ import annotations

import importlib
import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.task import Future

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.network.signing import channel_of

STREAM = "reliable"
_ID_BYTES = 4


@dataclass(frozen=True)
class ServiceRoute:
    """One forwarded service."""

    name: str
    srv_type: type

    @property
    def request_channel(self) -> int:
        """Frame channel of its requests."""
        return channel_of(self.name + "#request")

    @property
    def response_channel(self) -> int:
        """Frame channel of its answers."""
        return channel_of(self.name + "#response")


def parse_service(entry: str, key: str) -> ServiceRoute:
    """``"SERVICE pkg/srv/Name"`` -> ServiceRoute; ConfigError naming the parameter."""
    parts = entry.split()
    if len(parts) != 2 or not parts[0].startswith("/"):
        raise ConfigError("parameters", key, entry, "expected '/SERVICE pkg/srv/Name'")
    name, type_name = parts
    pkg, _, cls = type_name.partition("/srv/")
    try:
        srv_type = getattr(importlib.import_module(f"{pkg}.srv"), cls)
    except (ImportError, AttributeError, ValueError, TypeError):
        srv_type = None
    if not cls or srv_type is None:
        raise ConfigError("parameters", key, entry, f"unknown service type {type_name}")
    return ServiceRoute(name, srv_type)


def refusal(srv_type: type, reason: str) -> Any:
    """The Response of ``srv_type`` that says no, and why (module doc)."""
    response = srv_type.Response()
    if hasattr(response, "accepted"):
        response.accepted = False
    if hasattr(response, "reason"):
        response.reason = reason
    return response


def _frame(request_id: int, message: Any) -> bytes:
    return request_id.to_bytes(_ID_BYTES, "big") + serialize_message(message)


class ServiceRelay:
    """Both ends of the forwarded services of one gateway (module doc).

    ``send(stream, channel, payload)`` signs and publishes a frame; ``wake()``
    wakes the executor that runs ``local`` (an answer can arrive on the
    link's thread while the caller's coroutine waits on the local one).
    """

    def __init__(
        self,
        local: Node,
        serve: list[ServiceRoute],
        call: list[ServiceRoute],
        send: Callable[[str, int, bytes], None],
        wake: Callable[[], None],
        timeout_s: float,
    ) -> None:
        self.local, self._send, self._wake, self.timeout_s = local, send, wake, timeout_s
        self._ids = itertools.count(1)
        self._pending: dict[int, tuple[ServiceRoute, Future]] = {}
        self._answers: dict[int, ServiceRoute] = {r.response_channel: r for r in serve}
        self._requests: dict[int, tuple[ServiceRoute, Any]] = {}
        self.counts = {"forwarded": 0, "answered": 0, "refused": 0, "timed_out": 0}
        # A caller's coroutine waits for the answer inside its callback: the
        # services and their timeout timers must not exclude each other.
        self._group = ReentrantCallbackGroup()
        for route in serve:
            local.create_service(
                route.srv_type, route.name, self._server(route), callback_group=self._group
            )
        for route in call:
            client = local.create_client(route.srv_type, route.name)
            self._requests[route.request_channel] = (route, client)

    def handles(self, channel: int) -> bool:
        """Whether frames on ``channel`` are this relay's."""
        return channel in self._answers or channel in self._requests

    def on_frame(self, channel: int, payload: bytes) -> None:
        """A verified frame on one of :meth:`handles`' channels."""
        request_id = int.from_bytes(payload[:_ID_BYTES], "big")
        body = payload[_ID_BYTES:]
        if channel in self._answers:
            route = self._answers[channel]
            pending = self._pending.pop(request_id, None)
            if pending is not None and not pending[1].done():
                pending[1].set_result(deserialize_message(body, route.srv_type.Response))
                self._wake()
            return
        route, client = self._requests[channel]
        request = deserialize_message(body, route.srv_type.Request)
        self.counts["forwarded"] += 1
        if not client.service_is_ready():
            self.counts["refused"] += 1
            reason = f"no {route.name} server on the {self.local.get_name()} host"
            self._answer(route, request_id, refusal(route.srv_type, reason))
            return
        future = client.call_async(request)
        future.add_done_callback(lambda f: self._answer(route, request_id, f.result()))

    def _answer(self, route: ServiceRoute, request_id: int, response: Any) -> None:
        self.counts["answered"] += 1
        self._send(STREAM, route.response_channel, _frame(request_id, response))

    def _server(self, route: ServiceRoute):
        async def serve(request: Any, _response: Any) -> Any:
            request_id = next(self._ids)
            future = Future()
            self._pending[request_id] = (route, future)
            timer = self.local.create_timer(
                self.timeout_s, lambda: self._expire(request_id), callback_group=self._group
            )
            self.counts["forwarded"] += 1
            self._send(STREAM, route.request_channel, _frame(request_id, request))
            try:
                return await future
            finally:
                self.local.destroy_timer(timer)

        return serve

    def _expire(self, request_id: int) -> None:
        pending = self._pending.pop(request_id, None)
        if pending is None or pending[1].done():
            return
        route, future = pending
        self.counts["timed_out"] += 1
        reason = f"no answer from the peer's {route.name} within {self.timeout_s:g} s"
        future.set_result(refusal(route.srv_type, reason))
