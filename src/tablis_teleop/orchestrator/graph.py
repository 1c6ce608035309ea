"""Graph files: which node processes run, on which host, with which parameters.

A graph YAML (``config/graphs/<name>.yaml``)::

    name: delay_probe
    description: free text
    clock: realtime            # realtime | lockstep (nodes get use_sim_time)
    robot: g1                  # optional: its robot (--robot overrides; default talos)
    duration_s: 0              # default run length; 0 = until Ctrl-C
    hosts:                     # optional; without it everything runs on loopback
      master: {address: 10.231.0.1/24, clock_topic: /master/clock}
      slave:  {address: 10.231.0.2/24}
    link: {profile: nominal}   # config/netem/<profile>.yaml between the two hosts (or,
                               # in a one-host lockstep graph, between its two sides)
    nodes:
      - name: boundary_prober                      # ROS node name, unique
        executable: tablis_teleop.nodes.delay_prober  # Python module with main()
        host: master                               # required when hosts exist
        namespace: ""                              # optional ROS namespace
        params_files: [config/params/delay_prober.yaml]
        params: {role: boundary}
        remaps: {/old: /new}
        env: {KEY: value}
        restart: {policy: on-failure, max_restarts: 3, backoff_s: 0.5}
        outputs: [/delay/statistics]               # readiness: each publishes once

A host's ``clock_topic`` (default ``/clock``) names that host's sim clock:
every node on the host (and its graph_monitor) gets the remap
``/clock:=<clock_topic>``, unless the node remaps ``/clock`` itself, so two
lockstep sims on two hosts do not both publish ``/clock`` into one DDS
domain and each host's ``use_sim_time`` nodes follow their own sim.

Every problem found while loading raises ``ConfigError(file, key, value,
reason)``; nothing is started until the whole graph has loaded.
"""

from __future__ import annotations

import importlib.util
import ipaddress
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from tablis_teleop.core.config import DuplicateKeyError, safe_load_unique
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.paths import CONFIG_DIR, REPO_ROOT
from tablis_teleop.topics import CLOCK

LOCAL_HOST = "local"
CLOCK_TOPIC = CLOCK

_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_TOPIC_RE = re.compile(r"^(/[A-Za-z][A-Za-z0-9_]*)+$")
_RESTART_POLICIES = ("never", "on-failure", "always")
_CLOCKS = ("realtime", "lockstep")


@dataclass(frozen=True)
class RestartPolicy:
    """When a node process that exited is started again."""

    policy: str = "never"  # never | on-failure | always
    max_restarts: int = 3
    backoff_s: float = 0.5  # first delay; doubles on each restart


@dataclass(frozen=True)
class NodeSpec:
    """One node process of a graph."""

    name: str
    executable: str
    host: str
    namespace: str = ""
    params_files: tuple[Path, ...] = ()
    params: Mapping[str, Any] = field(default_factory=dict)
    remaps: Mapping[str, str] = field(default_factory=dict)
    env: Mapping[str, str] = field(default_factory=dict)
    restart: RestartPolicy = RestartPolicy()
    outputs: tuple[str, ...] = ()

    @property
    def fqn(self) -> str:
        """Fully qualified ROS node name, e.g. ``/ns/name``."""
        ns = "/" + self.namespace.strip("/") if self.namespace.strip("/") else ""
        return f"{ns}/{self.name}"


@dataclass(frozen=True)
class HostSpec:
    """An emulated host: a network namespace with one address on the link."""

    name: str
    address: str  # with prefix length, e.g. 10.231.0.1/24
    clock_topic: str = CLOCK_TOPIC  # this host's sim clock (see module docstring)


@dataclass(frozen=True)
class Graph:
    """A loaded, validated graph file."""

    name: str
    path: Path
    description: str
    clock: str
    duration_s: float
    hosts: tuple[HostSpec, ...]
    link_profile: str | None
    nodes: tuple[NodeSpec, ...]
    robot: str | None = None

    @property
    def multi_host(self) -> bool:
        """True when the nodes run in emulated hosts (network namespaces)."""
        return bool(self.hosts)

    def clock_topic(self, host: str) -> str:
        """The sim clock topic of ``host`` (``/clock`` unless its spec names another)."""
        return next((h.clock_topic for h in self.hosts if h.name == host), CLOCK_TOPIC)

    def host_names(self) -> tuple[str, ...]:
        """Host names in file order (``("local",)`` for a single-host graph)."""
        return tuple(h.name for h in self.hosts) or (LOCAL_HOST,)


def graph_path(name_or_path: str) -> Path:
    """``config/graphs/<name>.yaml`` for a bare name, else the path itself."""
    if name_or_path.endswith((".yaml", ".yml")) or "/" in name_or_path:
        return Path(name_or_path)
    return CONFIG_DIR / "graphs" / f"{name_or_path}.yaml"


def available_graphs() -> list[str]:
    """Names of the graphs shipped in config/graphs."""
    return sorted(p.stem for p in (CONFIG_DIR / "graphs").glob("*.yaml"))


def load_yaml(path: Path) -> Any:
    """Parse a YAML file; ConfigError naming the file (and line) if unreadable.

    A key given twice in one mapping is an error too (naming the key and its line).
    """
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(str(path), "<file>", None, "file not found") from None
    except OSError as exc:
        raise ConfigError(str(path), "<file>", None, f"cannot read: {exc.strerror}") from None
    try:
        return safe_load_unique(text)
    except DuplicateKeyError as exc:
        raise ConfigError(str(path), str(exc.key), None, str(exc)) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "<file>"
        raise ConfigError(str(path), where, None, f"invalid YAML: {exc}") from None


class _Reader:
    """Typed access to a mapping that reports file and dotted key on errors."""

    def __init__(self, source: Path, data: Any, prefix: str = "") -> None:
        self.source = str(source)
        self.prefix = prefix
        if not isinstance(data, Mapping):
            raise ConfigError(
                self.source, prefix.rstrip(".") or "<root>", data, "expected a mapping"
            )
        self.data = data

    def key(self, name: str) -> str:
        return self.prefix + name

    def fail(self, name: str, value: Any, reason: str) -> ConfigError:
        return ConfigError(self.source, self.key(name), value, reason)

    def check_keys(self, allowed: set[str]) -> None:
        for name in self.data:
            if name not in allowed:
                raise self.fail(
                    str(name), self.data[name], f"unknown key (known: {sorted(allowed)})"
                )

    def get(
        self,
        name: str,
        kind: type | tuple[type, ...],
        default: Any = ...,
    ) -> Any:
        if name not in self.data or self.data[name] is None:
            if default is ...:
                raise self.fail(name, None, "required key is missing")
            return default
        value = self.data[name]
        if isinstance(value, bool) and kind in (int, float, (int, float)):
            raise self.fail(name, value, "expected a number")
        if not isinstance(value, kind):
            expected = (
                kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            )
            raise self.fail(name, value, f"expected {expected}")
        return value

    def sub(self, name: str, data: Any) -> _Reader:
        return _Reader(Path(self.source), data, self.key(name) + ".")


def _resolve_path(raw: str, graph_file: Path) -> Path:
    path = Path(raw)
    if path.is_absolute():
        return path
    for base in (REPO_ROOT, graph_file.parent):
        if (base / path).exists():
            return base / path
    return REPO_ROOT / path


def _module_exists(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def _load_restart(r: _Reader) -> RestartPolicy:
    r.check_keys({"policy", "max_restarts", "backoff_s"})
    policy = r.get("policy", str, "never")
    if policy not in _RESTART_POLICIES:
        raise r.fail("policy", policy, f"not one of {list(_RESTART_POLICIES)}")
    max_restarts = r.get("max_restarts", int, 3)
    if max_restarts < 0:
        raise r.fail("max_restarts", max_restarts, "must be >= 0")
    backoff_s = float(r.get("backoff_s", (int, float), 0.5))
    if not 0.0 <= backoff_s <= 60.0:
        raise r.fail("backoff_s", backoff_s, "must be within 0..60 s")
    return RestartPolicy(policy, max_restarts, backoff_s)


def _load_node(r: _Reader, graph_file: Path, hosts: tuple[str, ...]) -> NodeSpec:
    r.check_keys({"name", "executable", "host", "namespace", "params_files", "params", "remaps",
                  "env", "restart", "outputs"})  # fmt: skip
    name = r.get("name", str)
    if not _NAME_RE.match(name):
        raise r.fail("name", name, "must be a valid ROS node name ([A-Za-z][A-Za-z0-9_]*)")
    executable = r.get("executable", str)
    if not _module_exists(executable):
        raise r.fail("executable", executable, "no such Python module (expected e.g. "
                     "tablis_teleop.nodes.delay_prober)")  # fmt: skip
    host = r.get("host", str, LOCAL_HOST) if hosts == (LOCAL_HOST,) else r.get("host", str)
    if host not in hosts:
        raise r.fail("host", host, f"unknown host (hosts: {', '.join(hosts)})")
    params_files = []
    for i, raw in enumerate(r.get("params_files", list, [])):
        if not isinstance(raw, str):
            raise r.fail(f"params_files[{i}]", raw, "expected a path")
        path = _resolve_path(raw, graph_file)
        if not path.is_file():
            raise r.fail(f"params_files[{i}]", raw, "file not found")
        params_files.append(path)
    params = r.get("params", dict, {})
    remaps = r.get("remaps", dict, {})
    env = r.get("env", dict, {})
    for kind, mapping in (("remaps", remaps), ("env", env)):
        for k, v in mapping.items():
            if (
                not isinstance(k, str)
                or not isinstance(v, str | int | float)
                or isinstance(v, bool)
            ):
                raise r.fail(f"{kind}.{k}", v, "expected string keys and values")
    outputs = r.get("outputs", list, [])
    for i, topic in enumerate(outputs):
        if not isinstance(topic, str) or not topic.startswith("/"):
            raise r.fail(f"outputs[{i}]", topic, "expected an absolute topic name")
    restart = _load_restart(r.sub("restart", r.get("restart", dict, {})))
    return NodeSpec(
        name=name, executable=executable, host=host, namespace=r.get("namespace", str, ""),
        params_files=tuple(params_files), params=dict(params),
        remaps={str(k): str(v) for k, v in remaps.items()},
        env={str(k): str(v) for k, v in env.items()}, restart=restart, outputs=tuple(outputs),
    )  # fmt: skip


def _load_hosts(r: _Reader) -> tuple[HostSpec, ...]:
    raw = r.get("hosts", dict, {})
    hosts = []
    seen_addresses: set[str] = set()
    for name, spec in raw.items():
        if not isinstance(name, str) or not _NAME_RE.match(name) or name == LOCAL_HOST:
            raise r.fail(f"hosts.{name}", spec, "host names are identifiers other than 'local'")
        h = r.sub(f"hosts.{name}", spec if spec is not None else {})
        h.check_keys({"address", "clock_topic"})
        address = h.get("address", str)
        clock_topic = h.get("clock_topic", str, CLOCK_TOPIC)
        if not _TOPIC_RE.match(clock_topic):
            raise h.fail("clock_topic", clock_topic, "expected an absolute topic name, "
                         "e.g. /master/clock")  # fmt: skip
        try:
            iface = ipaddress.ip_interface(address)
        except ValueError:
            raise h.fail("address", address, "expected an IPv4 address with prefix, "
                         "e.g. 10.231.0.1/24") from None  # fmt: skip
        if "/" not in address or iface.version != 4 or iface.ip.is_loopback:
            raise h.fail("address", address, "expected a non-loopback IPv4 address with prefix")
        if str(iface.ip) in seen_addresses:
            raise h.fail("address", address, "address used by another host")
        seen_addresses.add(str(iface.ip))
        hosts.append(HostSpec(name, address, clock_topic))
    if len(hosts) not in (0, 2):
        raise r.fail("hosts", list(raw), "expected exactly two hosts (master and slave side) "
                     "joined by the emulated link, or none")  # fmt: skip
    if len(hosts) == 2:
        nets = {ipaddress.ip_interface(h.address).network for h in hosts}
        if len(nets) != 1:
            raise r.fail("hosts", [h.address for h in hosts], "both hosts must share one subnet")
    return tuple(hosts)


def load_graph(name_or_path: str) -> Graph:
    """Load and validate a graph (see module docstring)."""
    path = graph_path(name_or_path)
    if not path.is_file():
        known = ", ".join(available_graphs())
        raise ConfigError(str(path), "<file>", name_or_path, f"no such graph (known: {known})")
    r = _Reader(path, load_yaml(path))
    r.check_keys({"name", "description", "clock", "duration_s", "hosts", "link", "nodes", "robot"})
    clock = r.get("clock", str, "realtime")
    if clock not in _CLOCKS:
        raise r.fail("clock", clock, f"not one of {list(_CLOCKS)}")
    duration_s = float(r.get("duration_s", (int, float), 0.0))
    if duration_s < 0:
        raise r.fail("duration_s", duration_s, "must be >= 0")
    hosts = _load_hosts(r)
    host_names = tuple(h.name for h in hosts) or (LOCAL_HOST,)
    link = r.sub("link", r.get("link", dict, {}))
    link.check_keys({"profile"})
    profile = link.get("profile", str, None)
    if profile is not None and not hosts and clock != "lockstep":
        raise link.fail(
            "profile",
            profile,
            "a link profile needs two hosts, or a lockstep "
            "graph (the link between its master and slave sides in sim time)",
        )
    raw_nodes = r.get("nodes", list)
    if not raw_nodes:
        raise r.fail("nodes", raw_nodes, "a graph needs at least one node")
    nodes = []
    for i, raw in enumerate(raw_nodes):
        nodes.append(_load_node(r.sub(f"nodes[{i}]", raw), path, host_names))
    fqns = [n.fqn for n in nodes]
    for i, fqn in enumerate(fqns):
        if fqns.index(fqn) != i:
            raise r.fail(f"nodes[{i}].name", nodes[i].name, "duplicate node name")
    return Graph(
        name=r.get("name", str, path.stem), path=path, description=r.get("description", str, ""),
        clock=clock, duration_s=duration_s, hosts=hosts, link_profile=profile, nodes=tuple(nodes),
        robot=r.get("robot", str, None),
    )  # fmt: skip
