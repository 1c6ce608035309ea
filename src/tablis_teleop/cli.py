"""``teleop``: the project's command line (run graphs, the demo, benchmarks).

    teleop run --graph NAME [--link PROFILE] [--duration S] [--record BAG]
               [--set NODE.KEY=VALUE ...] [--robot R] [--scenario S] [--dry-run]
               [--foxglove [PORT]]
    teleop demo [--graph G] [--link PROFILE ...] [--scenario S] [--duration S]
                [--foxglove [PORT]]
    teleop analyze BAG [--out DIR]       # metrics.json + figures + report.html
    teleop analyze A B [--out DIR]       # A vs B: one table, overlaid figures (A/compare_B)
    teleop bench NAME [ARGS...]          # tablis_teleop.benchmarks.NAME
    teleop graphs                        # list the graphs in config/graphs
    teleop keygen PATH                   # a new link key (mode 0600) for two-host runs

Exit codes: 0 ok, 1 a node failed / not ready, 2 bad configuration or usage.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

import yaml

from tablis_teleop.core.errors import ConfigError, TeleopError


def _add_run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--graph", required=True, help="graph name (config/graphs/NAME.yaml) or path")
    p.add_argument("--link", help="link profile for two-host graphs (config/netem/NAME.yaml)")
    p.add_argument(
        "--duration",
        type=float,
        dest="duration_s",
        help="stop after S seconds (sim time for lockstep graphs)",
    )
    p.add_argument("--record", type=Path, help="record all topics to this new bag directory")
    p.add_argument("--set", action="append", default=[], dest="sets", metavar="NODE.KEY=VALUE",
                   help="override a node parameter (highest layer; repeatable)")  # fmt: skip
    p.add_argument(
        "--robot", help="robot: config/robots/NAME.yaml (+ tuned config/params/robots/NAME.yaml)"
    )
    p.add_argument("--scenario", help="scenario parameter layer (config/scenarios/NAME.yaml)")
    p.add_argument(
        "--domain-id", type=int, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or per-pid)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the link emulator")
    p.add_argument("--readiness-timeout", type=float, default=30.0, dest="readiness_timeout_s")
    p.add_argument("--dry-run", action="store_true", help="print the resolved plan, start nothing")
    p.add_argument("--only-host", help="run only this host's nodes, on this machine's network")
    p.add_argument(
        "--address",
        action="append",
        default=[],
        dest="addresses",
        metavar="HOST=IPV4",
        help="real address of a graph host (with --only-host)",
    )
    p.add_argument(
        "--key",
        type=Path,
        help="link key file of a two-host graph (teleop keygen); needed with --only-host, "
        "default for emulated hosts: a new key per run",
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        dest="faults",
        metavar="KIND:NODE@T[+D]",
        help="inject a fault: kill:NODE@T (SIGKILL; restart per policy) or freeze:NODE@T+D "
        "(SIGSTOP, SIGCONT D wall s later); T in sim s (lockstep); repeatable",
    )
    _add_foxglove_arg(p)
    p.add_argument(
        "--verbose",
        action="store_true",
        default=os.environ.get("TABLIS_VERBOSE", "") == "1",
        help="every node line on the terminal too (default: warnings, errors and summaries; "
        "all lines are in RUN/logs/NODE.log; TABLIS_VERBOSE=1 sets it)",
    )
    p.add_argument(
        "--peer-timeout",
        type=float,
        default=30.0,
        dest="peer_timeout_s",
        help="how long --only-host waits for the peer host (s)",
    )


def _add_foxglove_arg(p: argparse.ArgumentParser) -> None:
    from tablis_teleop.orchestrator.live_view import DEFAULT_PORT

    p.add_argument("--foxglove", nargs="?", type=int, const=DEFAULT_PORT, default=None,
                   dest="foxglove_port", metavar="PORT",
                   help=f"serve a live view on ws://127.0.0.1:PORT (Foxglove; default "
                   f"{DEFAULT_PORT}, 0 = a free port, printed); one-host graphs only")  # fmt: skip


def _options(args: argparse.Namespace):
    from tablis_teleop.orchestrator.run import RunOptions

    return RunOptions(
        graph=args.graph, link=args.link, duration_s=args.duration_s, record=args.record,
        sets=tuple(args.sets), robot=args.robot, scenario=args.scenario, domain_id=args.domain_id,
        readiness_timeout_s=args.readiness_timeout_s, seed=args.seed, only_host=args.only_host,
        addresses=tuple(args.addresses), peer_timeout_s=args.peer_timeout_s, key=args.key,
        faults=tuple(args.faults), foxglove_port=args.foxglove_port, verbose=args.verbose,
    )  # fmt: skip


def cmd_run(args: argparse.Namespace) -> int:
    """``teleop run``."""
    from tablis_teleop.orchestrator.run import execute, make_plan

    plan = make_plan(_options(args))
    if args.dry_run:
        print(yaml.safe_dump(plan.to_dict(), sort_keys=False), end="")
        return 0
    from tablis_teleop.orchestrator.live_view import announce

    announce(plan.nodes)
    return execute(plan)


def cmd_demo(args: argparse.Namespace) -> int:
    """``teleop demo``: the bilateral system (default) run, recorded and analysed."""
    from tablis_teleop.demo import run_demo

    return run_demo(links=args.link or None, duration_s=args.duration_s, graph=args.graph,
                    scenario=args.scenario, out_dir=args.out,
                    foxglove_port=args.foxglove_port)  # fmt: skip


def cmd_analyze(args: argparse.Namespace) -> int:
    """``teleop analyze BAG``: metrics, figures and the HTML report of a recording."""
    from tablis_teleop.analysis.bags import BagError
    from tablis_teleop.analysis.report import analyze

    if len(args.bag) > 2:
        print(f"teleop analyze: one bag, or two to compare (got {len(args.bag)})", file=sys.stderr)
        return 2
    if len(args.bag) == 2:
        return _analyze_compare(args.bag[0], args.bag[1], args.out)
    try:
        result = analyze(args.bag[0], args.out)
    except BagError as exc:
        print(f"teleop analyze: {exc}", file=sys.stderr)
        return 2
    for warning in result.warnings:
        print(f"teleop analyze: warning: {warning}", file=sys.stderr)
    for fig in result.figures:
        if fig.skipped:
            print(f"teleop analyze: skipped figure {fig.spec.name}: {fig.skipped}", file=sys.stderr)
    print(result.report.resolve())
    return 0


def _analyze_compare(bag_a: Path, bag_b: Path, out: Path | None) -> int:
    """``teleop analyze A B``: the two runs side by side (analysis/compare_report.py)."""
    from tablis_teleop.analysis.bags import BagError
    from tablis_teleop.analysis.compare_report import compare_runs

    try:
        result = compare_runs(bag_a, bag_b, out)
    except BagError as exc:
        print(f"teleop analyze: {exc}", file=sys.stderr)
        return 2
    for warning in result.warnings:
        print(f"teleop analyze: warning: {warning}", file=sys.stderr)
    for name, reason in result.skipped:
        print(f"teleop analyze: skipped figure {name}: {reason}", file=sys.stderr)
    print(result.report.resolve())
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """``teleop bench NAME ...``."""
    try:
        module = importlib.import_module(f"tablis_teleop.benchmarks.{args.name}")
    except ModuleNotFoundError:
        import pkgutil

        import tablis_teleop.benchmarks as b

        names = sorted(m.name for m in pkgutil.iter_modules(b.__path__))
        print(f"teleop bench: unknown benchmark {args.name!r} (known: {', '.join(names)})",
              file=sys.stderr)  # fmt: skip
        return 2
    return int(module.main(args.rest) or 0)


def cmd_graphs(_args: argparse.Namespace) -> int:
    """``teleop graphs``."""
    from tablis_teleop.orchestrator.graph import available_graphs, load_graph

    for name in available_graphs():
        g = load_graph(name)
        where = "two hosts" if g.multi_host else "one host"
        print(f"{name:24s} {where:9s} {len(g.nodes):2d} nodes  {g.description}")
    return 0


def cmd_keygen(args: argparse.Namespace) -> int:
    """``teleop keygen PATH``: a new link key; prints its fingerprint, never the key."""
    from tablis_teleop.link_key import write_new_key

    fingerprint = write_new_key(args.path)
    print(f"wrote a new link key to {args.path} (mode 0600), fingerprint {fingerprint}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argparse tree of ``teleop``."""
    parser = argparse.ArgumentParser(prog="teleop", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a graph")
    _add_run_args(run)
    run.set_defaults(func=cmd_run)
    demo = sub.add_parser("demo", help="the main job: run the bilateral system, record, analyse")
    demo.add_argument("--link", action="append",
                      help="link profile (bilateral: the first, default nominal; "
                           "delay_probe: each, default all three)")  # fmt: skip
    demo.add_argument("--duration", type=float, default=None, dest="duration_s",
                      help="sim s (lockstep graphs); wall s for delay_probe")  # fmt: skip
    demo.add_argument(
        "--graph",
        default=None,
        help="bilateral_two_host (default), bilateral_local, unilateral, delay_probe",
    )
    demo.add_argument("--scenario", default=None, help="operator scenario (config/scenarios)")
    demo.add_argument("--out", type=Path, default=None, help="output directory "
                      "(default: runs/demo-<time>)")  # fmt: skip
    _add_foxglove_arg(demo)
    demo.set_defaults(func=cmd_demo)
    analyze = sub.add_parser("analyze", help="metrics, figures and an HTML report of a bag")
    analyze.add_argument(
        "bag", type=Path, nargs="+", metavar="BAG",
        help="recording (teleop run --record BAG); two: compare A with B",
    )  # fmt: skip
    analyze.add_argument(
        "--out", type=Path, help="output directory (default: BAG/analysis; A/compare_<B>)"
    )
    analyze.set_defaults(func=cmd_analyze)
    bench = sub.add_parser("bench", help="run a benchmark command")
    bench.add_argument("name")
    bench.add_argument("rest", nargs=argparse.REMAINDER)
    bench.set_defaults(func=cmd_bench)
    mode = sub.add_parser("mode", help="ask the running graph for a mode change (SetTeleopMode)")
    from tablis_teleop import mode_request

    mode_request.add_arguments(mode)
    mode.set_defaults(func=mode_request.main)
    graphs = sub.add_parser("graphs", help="list graphs")
    graphs.set_defaults(func=cmd_graphs)
    keygen = sub.add_parser("keygen", help="write a new link key (32 bytes, mode 0600)")
    keygen.add_argument("path", type=Path, help="key file to create (must not exist)")
    keygen.set_defaults(func=cmd_keygen)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of bringup_scripts/teleop."""
    args = build_parser().parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"teleop: configuration error: {exc}", file=sys.stderr)
        return 2
    except TeleopError as exc:
        print(f"teleop: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
