"""The live view's Foxglove WebSocket server (foxglove-sdk), on 127.0.0.1 only.

:func:`start_server` binds the SDK's server to ``SERVE_HOST`` (loopback: the
network rule) and turns a bind failure (port in use, no permission) into a
:class:`~tablis_teleop.core.errors.ConfigError` naming the port.
:class:`SubscriptionWatch` is its listener: it notes each new subscription
(the SDK calls it from its own thread), so what is sent once per subscriber
(the meshes) goes out when one comes.
"""

from __future__ import annotations

from typing import Any

import foxglove
from foxglove.websocket import ServerListener

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.view import SERVE_HOST


class SubscriptionWatch(ServerListener):
    """Remembers which channels a client newly subscribed to (called on the SDK's thread)."""

    def __init__(self) -> None:
        self.new_topics: set[str] = set()

    def on_subscribe(self, client: object, channel: Any) -> None:
        """A client subscribed to ``channel``."""
        self.new_topics.add(str(channel.topic))

    def take(self, topic: str) -> bool:
        """Whether ``topic`` got a new subscriber since the last call."""
        if topic not in self.new_topics:
            return False
        self.new_topics.discard(topic)
        return True


def start_server(
    port: int, context: foxglove.Context, listener: SubscriptionWatch
) -> foxglove.WebSocketServer:
    """The SDK's WebSocket server on 127.0.0.1:``port``; ConfigError when it cannot bind."""
    try:
        return foxglove.start_server(
            name="tablis_teleop live view",
            host=SERVE_HOST,
            port=port,
            context=context,
            server_listener=listener,
        )
    except RuntimeError as exc:  # FoxgloveError: failed to bind
        raise ConfigError(
            "live_view", "port", port, f"cannot serve on {SERVE_HOST}: {exc}"
        ) from exc
