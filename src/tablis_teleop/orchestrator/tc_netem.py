"""Apply a link profile with the kernel's ``tc netem`` (real machines, docker).

The emulated hosts use the user-space emulator (this build machine's kernel
has no netem). On a real machine or in the docker compose set-up the same
profile is applied to one interface with ``tc qdisc ... netem``: one-way
delay, jitter and its distribution, loss. What netem cannot express —
interference stalls, periodic background load, Gilbert–Elliott bursts — is
refused with a clear message unless ``allow_partial`` (then it is listed as
dropped). Scheduled outages (profile ``outages``) are always refused, even
with ``allow_partial``: netem has no time base to schedule them, and a run
that expects an outage and silently gets none would test nothing. netem
applies to egress only, so put the profile on the slave's interface for the
slave -> master direction and on the master's for the other, or on one side
with the round trip in mind.

    python -m tablis_teleop.orchestrator.tc_netem IFACE PROFILE [--direction forward|reverse]
        [--allow-partial] [--dry-run]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

from tablis_teleop.core.errors import ConfigError, TeleopError
from tablis_teleop.core.network.profiles import LinkProfile, load_profile
from tablis_teleop.paths import CONFIG_DIR

_NETEM_DISTRIBUTIONS = {"normal": "normal", "pareto": "pareto", "paretonormal": "paretonormal"}


class NetemError(TeleopError):
    """tc is missing, not permitted, or the kernel has no netem."""


def netem_args(profile: LinkProfile, direction: str = "forward",
               allow_partial: bool = False) -> tuple[list[str], list[str]]:  # fmt: skip
    """``tc qdisc`` netem arguments for ``profile`` and the features left out.

    Raises:
        ConfigError: the profile uses features netem lacks and not ``allow_partial``.

    """
    delay_ms = profile.delay_ms.forward if direction == "forward" else profile.delay_ms.reverse
    args = ["netem", "delay", f"{delay_ms:g}ms"]
    if profile.jitter_ms > 0.0:
        args.append(f"{profile.jitter_ms:g}ms")
        if profile.distribution in _NETEM_DISTRIBUTIONS:
            args += ["distribution", _NETEM_DISTRIBUTIONS[profile.distribution]]
    if profile.loss_pct > 0.0:
        args += ["loss", f"{profile.loss_pct:g}%"]
    if profile.bandwidth_mbit > 0.0:
        args += ["rate", f"{profile.bandwidth_mbit:g}mbit"]
    args += ["limit", str(profile.queue_limit_frames)]
    dropped = []
    if profile.spikes.active:
        dropped.append("spikes (interference stalls)")
    if profile.load.active:
        dropped.append("load (periodic background load)")
    if profile.outages:
        # netem has no notion of time: it cannot take the link down at a
        # given instant. Never silently dropped, even with allow_partial:
        # a run that expects an outage and gets none tests nothing.
        raise ConfigError(profile.name, "outages", [o.start_s for o in profile.outages],
                          "tc netem cannot schedule link outages (it has no time base); "
                          "run the profile through the user-space link emulator "
                          "(the emulated hosts of teleop run)")  # fmt: skip
    if profile.burst.enter_pct > 0.0:
        dropped.append("burst (Gilbert-Elliott loss)")
    if profile.distribution == "uniform" and profile.jitter_ms > 0.0:
        dropped.append("uniform jitter (netem: no distribution table)")
    if dropped and not allow_partial:
        raise ConfigError(profile.name, "profile", profile.name,
                          "tc netem cannot express: " + ", ".join(dropped)
                          + " (use the emulated hosts, or --allow-partial)")  # fmt: skip
    return args, dropped


def apply(interface: str, profile: LinkProfile, direction: str = "forward",
          allow_partial: bool = False, dry_run: bool = False) -> list[str]:  # fmt: skip
    """Replace ``interface``'s root qdisc with the profile's netem; return the command."""
    args, _dropped = netem_args(profile, direction, allow_partial)
    command = ["tc", "qdisc", "replace", "dev", interface, "root", *args]
    if dry_run:
        return command
    if shutil.which("tc") is None:
        raise NetemError("tc not found: install iproute2 (apt-get install iproute2)")
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        detail = result.stderr.strip()
        if "Operation not permitted" in detail:
            detail += " (needs CAP_NET_ADMIN: docker run --cap-add NET_ADMIN, or root)"
        elif "Specified qdisc kind is unknown" in detail:
            detail += " (this kernel has no sch_netem; use the emulated hosts instead)"
        raise NetemError(f"{' '.join(command)}: {detail}")
    return command


def main(argv: list[str] | None = None) -> int:
    """Command line (see module docstring)."""
    p = argparse.ArgumentParser(prog="tc_netem", description=__doc__.split("\n\n")[0])
    p.add_argument("interface")
    p.add_argument("profile", help="profile name (config/netem/NAME.yaml) or path")
    p.add_argument("--direction", choices=("forward", "reverse"), default="forward")
    p.add_argument("--allow-partial", action="store_true")
    p.add_argument("--dry-run", action="store_true")
    a = p.parse_args(argv)
    path = Path(a.profile)
    if not path.suffix:
        path = CONFIG_DIR / "netem" / f"{a.profile}.yaml"
    try:
        profile = load_profile(path)
        command = apply(a.interface, profile, a.direction, a.allow_partial, a.dry_run)
    except (ConfigError, NetemError) as exc:
        print(f"tc_netem: {exc}", file=sys.stderr)
        return 2
    _args, dropped = netem_args(profile, a.direction, allow_partial=True)
    print(("would run: " if a.dry_run else "applied: ") + " ".join(command))
    if dropped:
        print("not expressible in netem, left out: " + ", ".join(dropped))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
