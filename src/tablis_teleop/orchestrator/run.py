"""Plan and run a graph: hosts, link, node processes, readiness, recording, stop.

``make_plan`` loads and validates everything (graph, parameters of every
node, link profile) and changes nothing on the machine; ``--dry-run`` prints
it.

Link time. In a lockstep graph with a link (two emulated hosts, or one host
whose graph declares ``link``) the profile is applied in *sim* time by the
receiving stages (``lockstep.link_mode`` sim: every delay, stall, load period
and outage is what the robot's control loops experience, whatever the
machine's real-time factor, and two runs with one seed are bit-identical);
the emulated link between the namespaces then forwards the real DDS traffic
unimpaired (profile ``ideal``). A per-host run (``--only-host``, two real
machines) keeps wall time: the real network (or ``tc netem``) delays the
traffic, stages take the newest sample (``link_mode`` wall) and tablis_sim
paces itself on the slave's clock. A realtime graph with two hosts has the
emulator apply the profile in wall time. ``Plan.link_time`` says which, and
the run's ``run.yaml`` records it.

``execute`` then creates the emulated hosts (two-host graphs), starts one
``graph_monitor`` per host, starts the nodes in file order (each waits until
the previous one is discoverable), waits until every declared output has
published, runs for the duration (or until Ctrl-C / a node fails), and stops
the whole tree. In lockstep graphs the duration is sim time, counted on the
host whose clock advanced least since the graph became ready; every node and
monitor of a host with a ``clock_topic`` is remapped to it (:mod:`.graph`).
Trust boundary. In a two-host graph every node discovers only its own host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` in its namespace, or on its
machine); each host's ``link_gateway`` node is the one process with a DDS
participant on the link, and what crosses it is signed with the link key
(:mod:`tablis_teleop.nodes.link_gateway`). The key is ``--key FILE``
(``teleop keygen``; needed for a per-host run, where both machines must hold
the same file); an emulated two-host run without ``--key`` writes a fresh one
into its run directory (mode 0600). The run prints the key's fingerprint,
never the key.

Exit code: 0 when no node failed, 1 when one did (or the graph
never became ready), 2 for a configuration error found before starting.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import json
import os
import shutil
import signal
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from tablis_teleop.core.errors import ConfigError, TeleopError
from tablis_teleop.core.kinematics.robot_names import DEFAULT_ROBOT
from tablis_teleop.core.network.profiles import LinkProfile, ideal_profile, load_profile
from tablis_teleop.orchestrator.faults import Fault, FaultInjector, check_fault_nodes, parse_fault
from tablis_teleop.orchestrator.graph import (
    CLOCK_TOPIC,
    CONFIG_DIR,
    LOCAL_HOST,
    REPO_ROOT,
    Graph,
    RestartPolicy,
    load_graph,
)
from tablis_teleop.orchestrator.params import (
    check_sets_target_nodes,
    config_class,
    nest_for_yaml,
    resolve_params,
    robot_layer_path,
    write_params_file,
)
from tablis_teleop.orchestrator.progress import RunProgress
from tablis_teleop.orchestrator.supervisor import LogSink, ManagedProcess, stop_all

MONITOR_MODULE = "tablis_teleop.nodes.graph_monitor"
GATEWAY_MODULE = "tablis_teleop.nodes.link_gateway"
RUN_KEY_NAME = "link.key"  # the per-run key of an emulated two-host run without --key
RUN_STATE_DIR = "state"  # what restarted nodes read back (state_values)
# Environment variables that could widen discovery or change the middleware.
_SCRUBBED_ENV = ("ROS_STATIC_PEERS", "ROS_LOCALHOST_ONLY", "RMW_IMPLEMENTATION",
                 "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE",
                 "ROS_DISCOVERY_SERVER")  # fmt: skip


@dataclass(frozen=True)
class RunOptions:
    """What the user asked for on the command line."""

    graph: str
    link: str | None = None
    duration_s: float | None = None
    record: Path | None = None
    sets: tuple[str, ...] = ()
    robot: str | None = None
    scenario: str | None = None
    domain_id: int | None = None
    readiness_timeout_s: float = 30.0
    seed: int = 0
    run_dir: Path | None = None
    only_host: str | None = None
    addresses: tuple[str, ...] = ()  # "host=IPv4" overrides for --only-host
    peer_timeout_s: float = 30.0
    key: Path | None = None  # link key file (teleop keygen)
    faults: tuple[str, ...] = ()  # --fault specs (orchestrator/faults.py)
    verbose: bool = False  # every node line on the terminal (always in RUN/logs/NAME.log)
    foxglove_port: int | None = None  # --foxglove: add live_view (orchestrator/live_view.py)


@dataclass
class ProcessPlan:
    """One process to start."""

    name: str
    host: str
    module: str
    fqn: str
    params: dict[str, Any]
    remaps: dict[str, str]
    env: dict[str, str]
    restart: RestartPolicy
    outputs: tuple[str, ...] = ()
    namespace: str = ""


@dataclass
class Plan:
    """Everything ``execute`` will do, fully resolved."""

    graph: Graph
    options: RunOptions
    run_dir: Path
    domain_id: int
    profile: LinkProfile | None
    profile_path: Path | None
    host_addresses: dict[str, str] = field(default_factory=dict)
    link_time: str = "none"  # sim | wall | none (module doc)
    monitors: list[ProcessPlan] = field(default_factory=list)
    nodes: list[ProcessPlan] = field(default_factory=list)
    key_path: Path | None = None  # the link key the gateways use
    key_fingerprint: str | None = None  # None: a per-run key, written by execute()
    faults: list[Fault] = field(default_factory=list)

    @property
    def robot(self) -> str:
        """The humanoid of the run: ``--robot``, else the graph's, else the default one."""
        return self.options.robot or self.graph.robot or DEFAULT_ROBOT

    @property
    def duration_s(self) -> float:
        """Run length (0: until Ctrl-C)."""
        return (
            self.options.duration_s
            if self.options.duration_s is not None
            else self.graph.duration_s
        )

    def to_dict(self) -> dict[str, Any]:
        """The plan as plain data (printed by --dry-run, saved beside bags)."""
        hosts = {name: {"address": a} for name, a in self.host_addresses.items()} or {
            LOCAL_HOST: {"network": "host loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)"}
        }
        if self.options.only_host:
            hosts[self.options.only_host]["this_machine"] = True
        link = None
        if self.profile is not None:
            link = {"profile": self.profile.name, "file": str(self.profile_path),
                    "time": self.link_time, "applied_by": LINK_APPLIED_BY[self.link_time],
                    "seed": self.options.seed,
                    "parameters": yaml.safe_load(self.profile_path.read_text())}  # fmt: skip
        return {
            "graph": self.graph.name, "graph_file": str(self.graph.path),
            "clock": self.graph.clock, "duration_s": self.duration_s,
            "domain_id": self.domain_id, "run_dir": str(self.run_dir),
            "record": str(self.options.record) if self.options.record else None,
            "only_host": self.options.only_host,
            "robot": self.robot, "scenario": self.options.scenario,
            "hosts": hosts, "link": link,
            "link_key": str(self.key_path) if self.key_path else None,
            "faults": [f.spec for f in self.faults],
            "processes": [
                {"name": p.name, "host": p.host, "module": p.module, "node": p.fqn,
                 "env": {k: v for k, v in sorted(p.env.items()) if k in _plan_env_keys(p)},
                 "remaps": p.remaps, "restart": vars(p.restart) | {}, "outputs": list(p.outputs),
                 "params": nest_for_yaml(p.params)}
                for p in [*self.monitors, *self.nodes]
            ],
        }  # fmt: skip


LINK_APPLIED_BY = {
    "sim": "the receiving stages, in sim time (the emulated link forwards unimpaired)",
    "wall": "the network between the hosts, in wall time (tc netem / real Wi-Fi)",
    "emulator": "the user-space link emulator, in wall time",
    "none": "nothing",
}


def link_values(cls: type | None, link_time: str, profile_path: Path | None,
                seed: int) -> dict[str, Any]:  # fmt: skip
    """The run layer of a node's parameters: how its cross-link streams arrive."""
    names = {f.name for f in dataclasses.fields(cls)} if cls is not None else set()
    out: dict[str, Any] = {}
    if link_time in ("sim", "wall") and "lockstep" in names:
        out["lockstep.link_mode"] = link_time
        if link_time == "sim":
            out["lockstep.link_profile"] = str(profile_path)
            out["lockstep.link_seed"] = seed
    if link_time == "sim" and "pace_clock_topic" in names:
        out["pace_clock_topic"] = ""  # the link's lookahead paces the two sims
    return out


def state_values(cls: type | None, run_dir: Path, name: str) -> dict[str, Any]:
    """A node that keeps state across its restarts (a ``state_file`` field) keeps it here.

    ``RUN_STATE_DIR`` of the run directory, emptied when the run starts, so
    only a restart within the run finds a file.
    """
    names = {f.name for f in dataclasses.fields(cls)} if cls is not None else set()
    return (
        {"state_file": str(run_dir / RUN_STATE_DIR / f"{name}.json")}
        if "state_file" in names
        else {}
    )


def prepare_run_dir(run_dir: Path) -> None:
    """Create the run directory; a reused one loses the kept state of its last run.

    So a node finds a state file (:func:`state_values`) only after a restart
    within this run, never a mode left by an earlier one.
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(run_dir / RUN_STATE_DIR, ignore_errors=True)


def _plan_env_keys(p: ProcessPlan) -> set[str]:
    return {k for k in p.env if k.startswith(("ROS_", "FASTDDS_", "RMW_", "RCUTILS_"))} | set(
        p.env.get("_GRAPH_ENV_KEYS", "").split(",")
    )


def _default_domain_id() -> int:
    env = os.environ.get("ROS_DOMAIN_ID")
    if env is not None and env.isdigit():
        return int(env)
    return 1 + os.getpid() % 100


def _profile_path(name: str) -> Path:
    if name.endswith((".yaml", ".yml")) or "/" in name:
        return Path(name)
    return CONFIG_DIR / "netem" / f"{name}.yaml"


def _host_addresses(graph: Graph, options: RunOptions) -> dict[str, str]:
    addresses = {h.name: h.address for h in graph.hosts}
    for arg in options.addresses:
        host, sep, ip = arg.partition("=")
        if not sep or host not in addresses:
            reason = f"expected HOST=IPv4 with HOST one of {sorted(addresses)}"
            raise ConfigError("command line", "--address", arg, reason)
        try:
            ipaddress.IPv4Address(ip)
        except ValueError:
            raise ConfigError("command line", "--address", arg, "not an IPv4 address") from None
        addresses[host] = f"{ip}/{addresses[host].split('/')[1]}"
    return addresses


def _base_env(graph: Graph, domain_id: int, run_dir: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in _SCRUBBED_ENV}
    env.update({
        "ROS_DOMAIN_ID": str(domain_id),
        "PYTHONUNBUFFERED": "1",
        "RCUTILS_COLORIZED_OUTPUT": "0",
        "RCUTILS_CONSOLE_OUTPUT_FORMAT": "[{severity}] {message}",
        "ROS_LOG_DIR": str(run_dir / "ros_logs"),
        # Reproducible runs: string hashing (set iteration order) fixed in every process,
        # and one BLAS/OpenMP thread per process (deterministic sums; on 2 cores the
        # node processes are the parallelism).
        "PYTHONHASHSEED": "0",
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
    })  # fmt: skip
    # Every node discovers its own host only (in a two-host graph the gateways
    # carry what crosses: module doc). Between emulated hosts shared memory stays
    # off: it is one machine's, and must not join what the namespaces separate.
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if graph.multi_host:
        env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
    return env


def _link_key(graph: Graph, options: RunOptions, run_dir: Path) -> tuple[Path | None, str | None]:
    """(key file, fingerprint) of the gateways; fingerprint None: execute() writes a new key."""
    if not any(n.executable == GATEWAY_MODULE for n in graph.nodes):
        return None, None
    if options.key is not None:
        from tablis_teleop.core.network.signing import key_fingerprint
        from tablis_teleop.link_key import read_key

        return options.key.resolve(), key_fingerprint(read_key(options.key))
    if options.only_host is not None:
        reason = (
            "a per-host run needs the link key both machines share: "
            "teleop keygen FILE, copy FILE to the other machine, --key FILE"
        )
        raise ConfigError("command line", "--key", None, reason)
    return run_dir / RUN_KEY_NAME, None


def make_plan(options: RunOptions) -> Plan:
    """Load and validate everything; raises ConfigError naming file, key and value."""
    graph = load_graph(options.graph)
    live_view = None
    if options.foxglove_port is not None:
        from tablis_teleop.orchestrator.live_view import live_view_spec

        live_view = live_view_spec(graph, options.foxglove_port, options.only_host)
    check_sets_target_nodes(graph, options.sets, extra_nodes=[live_view] if live_view else [])
    if options.robot is not None:
        robot_layer_path(options.robot)  # refused before anything starts, listing the robots
    if options.link is not None and not graph.multi_host and graph.link_profile is None:
        reason = f"graph {graph.name!r} has no link (no hosts, no 'link' section)"
        raise ConfigError("command line", "--link", options.link, reason)
    if options.duration_s is not None and options.duration_s < 0:
        raise ConfigError("command line", "--duration", options.duration_s, "must be >= 0")
    profile_name = options.link or graph.link_profile
    profile, profile_path = None, None
    if graph.multi_host or graph.link_profile is not None:
        profile_path = _profile_path(profile_name or "ideal")
        profile = load_profile(profile_path)
    if options.seed < 0:
        raise ConfigError("command line", "--seed", options.seed, "must be >= 0")
    if options.only_host is not None:
        if not graph.multi_host:
            raise ConfigError("command line", "--only-host", options.only_host,
                              f"graph {graph.name!r} has no hosts")  # fmt: skip
        if options.only_host not in graph.host_names():
            raise ConfigError("command line", "--only-host", options.only_host,
                              f"unknown host (hosts: {', '.join(graph.host_names())})")  # fmt: skip
        if options.link is not None:
            raise ConfigError("command line", "--link", options.link,
                              "a per-host run uses the real network; apply a profile with "
                              "tc netem on the machine (docker/README.md)")  # fmt: skip
    elif options.addresses:
        raise ConfigError(
            "command line", "--address", options.addresses[0], "only with --only-host"
        )
    domain_id = options.domain_id if options.domain_id is not None else _default_domain_id()
    if not 0 <= domain_id <= 101:
        raise ConfigError("command line", "--domain-id", domain_id, "must be within 0..101")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run_dir = options.run_dir or REPO_ROOT / "runs" / f"{stamp}-{graph.name}-{os.getpid()}"
    base_env = _base_env(graph, domain_id, run_dir)
    addresses = _host_addresses(graph, options)
    key_path, fingerprint = _link_key(graph, options, run_dir)
    gateway_env = {"TABLIS_LINK_DISCOVERY_RANGE": "SUBNET"}  # across the emulated link
    if options.only_host is not None:
        # Real network: the gateway finds its peer by unicast, nothing else leaves the machine.
        peer = next(h for h in graph.host_names() if h != options.only_host)
        gateway_env = {"TABLIS_LINK_DISCOVERY_RANGE": "LOCALHOST",
                       "TABLIS_LINK_STATIC_PEERS": addresses[peer].split("/")[0]}  # fmt: skip
    if profile is None:
        link_time = "none"
    elif graph.clock != "lockstep":
        link_time = "emulator"
    else:
        link_time = "wall" if options.only_host is not None else "sim"
    if options.only_host is not None:
        profile, profile_path = None, None
    plan = Plan(graph, options, run_dir, domain_id, profile, profile_path, addresses, link_time,
                key_path=key_path, key_fingerprint=fingerprint)  # fmt: skip
    hosts_here = [options.only_host] if options.only_host else list(graph.host_names())
    for node in graph.nodes:
        if node.host not in hosts_here:
            continue
        robot = plan.robot
        run_values = link_values(config_class(node), link_time, profile_path, options.seed)
        if node.executable == GATEWAY_MODULE:
            run_values = {**run_values, "key_file": str(key_path)}
        run_values |= state_values(config_class(node), run_dir, node.name)
        params = resolve_params(graph, node, robot, options.scenario, options.sets, run_values)
        env = dict(base_env) | dict(node.env)
        env["_GRAPH_ENV_KEYS"] = ",".join(node.env)
        if node.executable == GATEWAY_MODULE:
            env |= gateway_env
            env["_GRAPH_ENV_KEYS"] = ",".join([*node.env, *gateway_env])
        plan.nodes.append(ProcessPlan(
            node.name, node.host, node.executable, node.fqn, params,
            host_remaps(graph, node.host, node.remaps), env, node.restart, node.outputs,
            node.namespace,
        ))  # fmt: skip
    if live_view is not None:  # a viewer: after the graph's nodes, no outputs awaited
        params = resolve_params(graph, live_view, plan.robot, options.scenario,
                                options.sets)  # fmt: skip
        plan.nodes.append(ProcessPlan(
            live_view.name, live_view.host, live_view.executable, live_view.fqn, params,
            host_remaps(graph, live_view.host, {}), dict(base_env), live_view.restart,
        ))  # fmt: skip
    for host in hosts_here:
        on_host = [n for n in graph.nodes if n.host == host]
        monitor_params: dict[str, Any] = {
            "expected_outputs": sorted({t for n in on_host for t in n.outputs}),
        }
        if options.record is not None:
            monitor_params["bag_path"] = str(options.record / host)
            # Lockstep: the bag's timeline is the host's sim clock (graph_monitor).
            monitor_params["log_time"] = "sim" if graph.clock == "lockstep" else "wall"
            if graph.multi_host:
                monitor_params["record_nodes"] = [n.fqn for n in on_host]
                # What a gateway brings from the other host is in that host's bag.
                gateways = [n for n in on_host if n.executable == GATEWAY_MODULE]
                received = [
                    str(e).split()[0] for n in gateways for e in n.params.get("receive", ())
                ]
                if received:
                    monitor_params["skip_topics"] = received
        name = f"graph_monitor_{host}"
        plan.monitors.append(ProcessPlan(
            name, host, MONITOR_MODULE, f"/{name}", monitor_params, host_remaps(graph, host, {}),
            dict(base_env), RestartPolicy("never"),
        ))  # fmt: skip
    plan.faults = [parse_fault(spec) for spec in options.faults]
    check_fault_nodes(plan.faults, [p.name for p in [*plan.monitors, *plan.nodes]])
    return plan


def host_remaps(graph: Graph, host: str, remaps: Mapping[str, str]) -> dict[str, str]:
    """A node's remaps plus its host's ``/clock:=<clock_topic>`` (the node's own wins)."""
    out = dict(remaps)
    clock_topic = graph.clock_topic(host)
    if clock_topic != CLOCK_TOPIC and CLOCK_TOPIC not in out:
        out[CLOCK_TOPIC] = clock_topic
    return out


def _argv(p: ProcessPlan, params_file: Path, prefix: list[str]) -> list[str]:
    argv = [*prefix, sys.executable, "-m", p.module, "--ros-args", "-r", f"__node:={p.name}"]
    if p.namespace:
        argv += ["-r", f"__ns:=/{p.namespace.strip('/')}"]
    for src, dst in p.remaps.items():
        argv += ["-r", f"{src}:={dst}"]
    return [*argv, "--params-file", str(params_file)]


class _Readiness:
    """What the per-host monitors have reported."""

    def __init__(self) -> None:
        self.nodes: dict[str, set[str]] = {}
        self.outputs: dict[str, set[str]] = {}
        self.sim_time_s: dict[str, float] = {}  # per host, from its own clock

    def on_line(self, monitor_name: str, text: str) -> bool:
        if not text.startswith('{"monitor"'):
            return False
        try:
            report = json.loads(text)["monitor"]
        except (ValueError, KeyError):
            return False
        host = monitor_name.removeprefix("graph_monitor_")
        self.nodes[host] = set(report["nodes"])
        self.outputs[host] = set(report["outputs_seen"])
        if "sim_time_s" in report:
            self.sim_time_s[host] = float(report["sim_time_s"])
        return True

    def sim_elapsed_s(self, since: dict[str, float]) -> float:
        """Sim time passed since ``since`` on the host whose clock advanced least."""
        if not self.sim_time_s:
            return 0.0
        return min(t - since.get(host, 0.0) for host, t in self.sim_time_s.items())


class _Stop(Exception):
    pass


def execute(plan: Plan, stream: Any = None) -> int:
    """Run ``plan`` (see module docstring); returns the exit code."""
    sink = LogSink(plan.run_dir / "logs", stream, verbose=plan.options.verbose)
    prepare_run_dir(plan.run_dir)
    (plan.run_dir / "plan.yaml").write_text(yaml.safe_dump(plan.to_dict(), sort_keys=False))
    if plan.key_path is not None:
        if plan.key_fingerprint is None:
            from tablis_teleop.link_key import write_new_key

            plan.key_path.unlink(missing_ok=True)  # a reused run directory's old key
            plan.key_fingerprint = write_new_key(plan.key_path)
            sink.info(f"link key: a new one for this run, fingerprint {plan.key_fingerprint}")
        else:
            sink.info(f"link key: {plan.key_path}, fingerprint {plan.key_fingerprint}")
    if plan.options.record is not None:
        if plan.options.record.exists():
            sink.info(f"error: {plan.options.record} already exists; choose a new bag path")
            return 2
        plan.options.record.mkdir(parents=True)
        shutil.copy(plan.run_dir / "plan.yaml", plan.options.record / "run.yaml")
    stop_requested: list[str] = []

    def on_signal(signum: int, _frame: object) -> None:
        stop_requested.append(signal.Signals(signum).name)

    old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        if plan.options.only_host is not None:
            return _run_one_host(plan, sink, stop_requested)
        if plan.graph.multi_host:
            from tablis_teleop.orchestrator.netns import EmulatedHosts, cleanup_stale

            for name in cleanup_stale():
                sink.info(f"removed namespace {name} left by a run that died")
            hosts = {h.name: h.address for h in plan.graph.hosts}
            run_id = f"{os.getpid() % 100000}"
            # Sim-time link: the stages apply the profile; the emulator only carries frames.
            emulated = ideal_profile() if plan.link_time == "sim" else plan.profile
            with EmulatedHosts(run_id, hosts, emulated, plan.options.seed) as net:
                sink.info("hosts up: " + ", ".join(
                    f"{h} ({net.netns_name(h)}, {net.address(h)})" for h in hosts)
                    + f"; link profile {plan.profile.name!r} applied by "
                    + LINK_APPLIED_BY[plan.link_time])  # fmt: skip
                on_ready = None
                if emulated.outages or emulated.spikes.active:
                    # Outages and stalls count from readiness, not from the emulator's start.
                    def on_ready(net=net) -> None:
                        armed = net.arm_link_schedule()
                        sink.info(f"link schedule armed at readiness; outages {armed['outages']} "
                                  "(emulator s)")  # fmt: skip

                code = _run_processes(plan, sink, {h: net.exec_prefix(h) for h in hosts},
                                      stop_requested, on_ready)  # fmt: skip
                stats = net.link_stats()
                (plan.run_dir / "link_stats.json").write_text(json.dumps(stats, indent=2))
                if plan.options.record is not None:
                    shutil.copy(plan.run_dir / "link_stats.json", plan.options.record)
            return code
        if plan.profile is not None:
            sink.info(f"link profile {plan.profile.name!r} applied by "
                      + LINK_APPLIED_BY[plan.link_time])  # fmt: skip
        return _run_processes(plan, sink, {LOCAL_HOST: []}, stop_requested)
    except TeleopError as exc:
        sink.info(f"error: {exc}")
        return 1
    finally:
        for s, handler in old_handlers.items():
            signal.signal(s, handler)


def _run_one_host(plan: Plan, sink: LogSink, stop_requested: list[str]) -> int:
    """``--only-host``: meet the peer (same graph, same interfaces), then run this side."""
    from tablis_teleop.orchestrator.peers import Hello, PeerError, PeerHandshake, interface_hashes

    host = plan.options.only_host
    assert host is not None  # the caller checked
    peer_host = next(h for h in plan.host_addresses if h != host)
    own_ip = plan.host_addresses[host].split("/")[0]
    peer_ip = plan.host_addresses[peer_host].split("/")[0]
    me = Hello(host, plan.graph.name, interface_hashes(), plan.key_fingerprint or "")
    try:
        handshake = PeerHandshake(me, own_ip, peer_ip)
    except PeerError as exc:
        sink.info(f"error: {exc}")
        return 2
    try:
        sink.info(f"host {host} ({own_ip}): waiting for peer {peer_host} at {peer_ip}")
        try:
            peer = handshake.wait_for_peer(plan.options.peer_timeout_s)
            handshake.check(peer, peer_host)
        except PeerError as exc:
            sink.info(f"error: {exc}")
            return 2
        sink.info(f"peer {peer_host} answered: same graph, {len(me.hashes)} interface types match")
        return _run_processes(plan, sink, {host: []}, stop_requested)
    finally:
        handshake.close()


def _wait(what: str, predicate: Any, processes: list[ManagedProcess], timeout_s: float,
          stop_requested: list[str]) -> None:  # fmt: skip
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if stop_requested:
            raise _Stop(stop_requested[0])
        for p in processes:
            p.poll(time.monotonic())
            if p.failed:
                raise TeleopError(f"{p.name} failed while waiting for {what}")
        if time.monotonic() > deadline:
            raise TeleopError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(0.05)


def _run_processes(plan: Plan, sink: LogSink, prefixes: dict[str, list[str]],
                   stop_requested: list[str], on_ready: Any = None) -> int:  # fmt: skip
    readiness = _Readiness()
    started: list[ManagedProcess] = []
    timeout_s = plan.options.readiness_timeout_s
    all_plans = [*plan.monitors, *plan.nodes]
    for p in all_plans:
        sink.register(p.name)
    if not plan.options.verbose:
        sink.info(f"node logs: {sink.log_dir} (--verbose: on the terminal too)")
    t0 = time.monotonic()
    code = 0
    injector: FaultInjector | None = None
    try:
        for index, p in enumerate(all_plans):
            params_file = plan.run_dir / "params" / f"{p.name}.yaml"
            write_params_file(params_file, p.params)
            proc = ManagedProcess(
                p.name, _argv(p, params_file, prefixes[p.host]),
                {k: v for k, v in p.env.items() if k != "_GRAPH_ENV_KEYS"}, p.restart, sink, index,
                on_line=readiness.on_line if p.module == MONITOR_MODULE else None,
            )  # fmt: skip
            proc.start()
            started.append(proc)
            if p.module == MONITOR_MODULE:
                _wait(f"{p.name} to report", lambda h=p.host: h in readiness.nodes, started,
                      timeout_s, stop_requested)  # fmt: skip
        # The nodes start side by side (their imports, models and DDS discovery
        # overlap); a lockstep chain needs no start order: its streams are
        # transient-local, so a stage that comes up late still gets t = 0.
        for p in plan.nodes:
            _wait(f"node {p.fqn} to be discoverable on host {p.host}",
                  lambda p=p: p.fqn in readiness.nodes.get(p.host, set()), started,
                  timeout_s, stop_requested)  # fmt: skip
        for p in plan.nodes:
            for topic in p.outputs:
                _wait(f"output {topic} of {p.name}",
                      lambda p=p, t=topic: t in readiness.outputs.get(p.host, set()), started,
                      timeout_s, stop_requested)  # fmt: skip
        sink.info(f"graph {plan.graph.name!r} ready in {time.monotonic() - t0:.1f} s "
                  f"({len(plan.nodes)} nodes, domain {plan.domain_id})")  # fmt: skip
        if on_ready is not None:
            on_ready()
        t_ready = time.monotonic()
        lockstep = plan.graph.clock == "lockstep"
        if plan.faults:
            hosts = {p.name: p.host for p in all_plans}
            by_name = {p.name: p for p in started}
            injector = FaultInjector(plan.faults, by_name, hosts, lockstep, sink)
        sim_ready_s = dict(readiness.sim_time_s)
        progress = RunProgress(sink.stream, plan.duration_s or None, "sim" if lockstep else "wall")
        sink.progress = progress
        # In lockstep the duration is sim time; a wall limit guards against a stuck graph.
        wall_limit_s = max(120.0, 60.0 * plan.duration_s) if lockstep else plan.duration_s
        while True:
            if stop_requested:
                raise _Stop(stop_requested[0])
            now = time.monotonic()
            if injector is not None:
                injector.poll(now, readiness.sim_time_s, now - t_ready)
            for proc in started:
                proc.poll(now)
            failed = [proc.name for proc in started if proc.failed]
            if failed:
                sink.info(f"stopping: {', '.join(failed)} failed")
                code = 1
                break
            nodes = [proc for proc in started if proc.name in {n.name for n in plan.nodes}]
            if nodes and all(proc.finished for proc in nodes):
                sink.info("all nodes finished")
                break
            sim_elapsed_s = readiness.sim_elapsed_s(sim_ready_s)
            plain = progress.update(sim_elapsed_s if lockstep else now - t_ready, now - t_ready)
            if plain is not None:
                sink.info(plain)
            if plan.duration_s and lockstep and sim_elapsed_s >= plan.duration_s:
                sink.info(f"duration {plan.duration_s:g} s of sim time reached "
                          f"(wall {now - t_ready:.1f} s)")  # fmt: skip
                break
            if plan.duration_s and now - t_ready >= wall_limit_s:
                if lockstep:
                    sink.info(f"stopping: {plan.duration_s:g} s of sim time not reached within "
                              f"{wall_limit_s:g} s of wall time")  # fmt: skip
                    code = 1
                else:
                    sink.info(f"duration {plan.duration_s:g} s reached")
                break
            time.sleep(0.05)
    except _Stop as stop:
        sink.info(f"{stop} received: stopping")
    except TeleopError as exc:
        sink.info(f"error: {exc}")
        code = 1
    finally:
        if sink.progress is not None:
            sink.progress.stop()
            sink.progress = None
        if injector is not None:
            injector.release()  # a frozen process must hear the stop
        # Nodes first (newest first), monitors last so the bags see everything.
        node_procs = [p for p in started if p.name not in {m.name for m in plan.monitors}]
        monitor_procs = [p for p in started if p.name in {m.name for m in plan.monitors}]
        stop_all(list(reversed(node_procs)), sink)
        time.sleep(0.2)
        stop_all(monitor_procs, sink)
        if injector is not None:
            injector.write(plan.run_dir, plan.options.record)
    if any(p.failed for p in started):
        code = 1
    return code
