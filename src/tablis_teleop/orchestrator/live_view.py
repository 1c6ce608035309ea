"""``--foxglove [PORT]``: the live_view node a plan gets on request.

:func:`live_view_spec` checks the request against the graph and returns the
node to add (:mod:`tablis_teleop.nodes.live_view`), on the graph's one host,
after every node of the graph; :mod:`.run` resolves its parameters like any
other node's (``--set live_view.KEY=VALUE`` works).

Emulated two-host graphs are refused (exit 2): their nodes run in network namespaces
that only reach each other over the emulated link, and a server bound to a
namespace's 127.0.0.1 is unreachable from the host. Serving it on the host
would need a process with a socket in both the host's and a robot host's
namespace, a second door through the trust boundary that the gateways are
the only one of, and it would still see one host's topics only. The
one-host twin of the bilateral graph, ``bilateral_local``, runs the same
nodes and can be viewed. A per-host run of a two-host graph on real machines
(``--only-host``) runs its nodes on the machine's own network: the view runs
beside them and shows that host's topics.
"""

from __future__ import annotations

import socket
from collections.abc import Iterable
from typing import Any

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.view import DEFAULT_PORT, SERVE_HOST  # noqa: F401 (DEFAULT_PORT: the CLI)
from tablis_teleop.orchestrator.graph import LOCAL_HOST, Graph, NodeSpec, RestartPolicy

LIVE_VIEW_NAME = "live_view"
LIVE_VIEW_MODULE = "tablis_teleop.nodes.live_view"
TABLIS_SIM_MODULE = "sim.tablis.nodes.tablis_sim"
HUMANOID_SIM_MODULE = "sim.nodes.humanoid_sim"


def check_port(port: int) -> None:
    """A port the view can serve on: 0 (any free one) or a free one in 1..65535."""
    if not 0 <= port <= 65535:
        raise ConfigError("command line", "--foxglove", port, "port must be within 0..65535")
    if port == 0:
        return
    probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    # As the SDK's server binds (SO_REUSEADDR): a port in TIME_WAIT is free for it too.
    probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        probe.bind((SERVE_HOST, port))
    except OSError as exc:
        raise ConfigError(
            "command line",
            "--foxglove",
            port,
            f"cannot serve on {SERVE_HOST}:{port}: {exc.strerror}",
        ) from None
    finally:
        probe.close()


def free_port() -> int:
    """A port on 127.0.0.1 that nothing listens on now (the kernel's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((SERVE_HOST, 0))
        return int(probe.getsockname()[1])


def live_view_url(nodes: Iterable[Any]) -> str | None:
    """``ws://127.0.0.1:PORT`` of the live_view among a plan's processes, or None."""
    for p in nodes:
        if p.module == LIVE_VIEW_MODULE:
            return f"ws://{SERVE_HOST}:{p.params['port']}"
    return None


def announce(nodes: Iterable[Any]) -> None:
    """Print the view's URL (the orchestrator's line; the node's own is in its log)."""
    url = live_view_url(nodes)
    if url is not None:
        print(f"live view: {url} (Foxglove: Open connection -> Foxglove WebSocket)", flush=True)


def live_view_spec(graph: Graph, port: int, only_host: str | None = None) -> NodeSpec:
    """The live_view node of ``graph`` serving on ``port``; ConfigError when refused.

    ``only_host`` (a per-host run on a real machine): the view runs on that host and
    shows what its nodes publish.
    """
    if graph.multi_host and only_host is None:
        reason = (
            f"graph {graph.name!r} runs on emulated hosts (network namespaces) whose "
            "loopback the host cannot reach; view its one-host twin instead "
            "(--graph bilateral_local)"
        )
        raise ConfigError("command line", "--foxglove", port, reason)
    if any(n.name == LIVE_VIEW_NAME for n in graph.nodes):
        raise ConfigError(str(graph.path), "nodes", LIVE_VIEW_NAME, "name taken by a graph node")
    check_port(port)
    # Port 0: chosen here, so the URL is known (and printed) before anything starts.
    port = port or free_port()
    host = only_host or LOCAL_HOST
    here = [n for n in graph.nodes if n.host == host] if graph.multi_host else list(graph.nodes)
    # Its robot comes with the run's robot layer (orchestrator.params.robot_values).
    params: dict[str, object] = {"port": port}
    master = next((n for n in here if n.executable == TABLIS_SIM_MODULE), None)
    if master is not None:
        params["show_master"] = True
        if master.params.get("description"):
            params["master_description"] = str(master.params["description"])
    # A viewer that crashes is started again; it never holds the graph.
    restart = RestartPolicy("on-failure", max_restarts=3, backoff_s=1.0)
    return NodeSpec(LIVE_VIEW_NAME, LIVE_VIEW_MODULE, host, params=params, restart=restart)
