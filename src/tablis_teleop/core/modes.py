"""Teleoperation mode state machine of the slave side (``SetTeleopMode``, thesis 6.2-6.3).

Exclusive states IDLE, SYNC, HOLD, ESTOP plus two options that are switched
on only while in SYNC: DUAL_ARM (task-oriented dual-arm mode: the relative
hand pose is fixed) and UNKNOWN_TERRAIN (slower landing, lower COM cut-off).

Transitions (every other request is refused with a reason and changes nothing)::

    any        -> ESTOP        always (safety first)
    ESTOP      -> HOLD, IDLE   (not straight back into SYNC)
    IDLE, HOLD -> SYNC
    SYNC       -> HOLD, IDLE
    IDLE, HOLD -> HOLD, IDLE
    same state                 accepted, nothing changes

Options: enabling needs SYNC; disabling is accepted in every state.
Entering IDLE switches both options off (IDLE restarts from the initial
posture; the options belong to a synchronised session).

Carrying guard: while both hands carry a load (each hand's downward force
above ``hand_load_threshold_n``) the dual-arm option may not be switched off
and IDLE (which drops it) is refused; when the hand loads are unknown (no
recent sensor sample) the same requests are refused too, since it is unknown
whether they are safe.

Across a restart (:func:`status_to_mapping`, :func:`status_from_mapping`):
the mode is kept as a small mapping, so a restarted mode manager resumes the
state it was in (an ESTOP stays an ESTOP); a kept mapping that cannot be read
restores ESTOP, since the state before the restart is then unknown.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from tablis_teleop.core.config import param
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.types import TeleopState


class ModeRequest(IntEnum):
    """The ``mode`` field of a ``SetTeleopMode`` request."""

    IDLE = 0
    SYNC = 1
    DUAL_ARM = 2
    UNKNOWN_TERRAIN = 3
    HOLD = 4
    ESTOP = 5


OPTIONS = (ModeRequest.DUAL_ARM, ModeRequest.UNKNOWN_TERRAIN)

# state -> states it may go to (ESTOP and "same state" handled separately).
_TRANSITIONS = {
    TeleopState.IDLE: {TeleopState.SYNC, TeleopState.HOLD},
    TeleopState.SYNC: {TeleopState.HOLD, TeleopState.IDLE},
    TeleopState.HOLD: {TeleopState.SYNC, TeleopState.IDLE},
    TeleopState.ESTOP: {TeleopState.HOLD, TeleopState.IDLE},
}


@dataclass(frozen=True)
class ModeConfig:
    """Thresholds of the mode guards."""

    hand_load_threshold_n: float = param(
        8.0, "a hand carries a load above this downward force (N)", lo=0.0, hi=1000.0
    )


@dataclass(frozen=True)
class ModeStatus:
    """State and options."""

    state: TeleopState = TeleopState.IDLE
    dual_arm: bool = False
    unknown_terrain: bool = False


@dataclass(frozen=True)
class ModeDecision:
    """Outcome of one request: accepted or not, why, and the status after it."""

    accepted: bool
    reason: str  # refusal reason, or a description of the accepted change
    status: ModeStatus
    changed: bool  # accepted and the status differs from before


def status_to_mapping(status: ModeStatus) -> dict[str, object]:
    """The status as plain values (what a restart reads back with :func:`status_from_mapping`)."""
    return {"state": status.state.name, "dual_arm": bool(status.dual_arm),
            "unknown_terrain": bool(status.unknown_terrain)}  # fmt: skip


def status_from_mapping(data: object, source: str) -> ModeStatus:
    """The status :func:`status_to_mapping` wrote.

    Raises:
        ConfigError: not a mapping of exactly those keys, an unknown state, a
            non-boolean option, or an option on outside SYNC (``source`` names
            the file).

    """
    keys = {"state", "dual_arm", "unknown_terrain"}
    if not isinstance(data, dict) or set(data) != keys:
        found = sorted(data) if isinstance(data, dict) else data
        raise ConfigError(source, "<root>", found, f"expected exactly the keys {sorted(keys)}")
    if data["state"] not in TeleopState.__members__:
        raise ConfigError(source, "state", data["state"],
                          f"not one of {list(TeleopState.__members__)}")  # fmt: skip
    for key in ("dual_arm", "unknown_terrain"):
        if not isinstance(data[key], bool):
            raise ConfigError(source, key, data[key], "expected true or false")
    status = ModeStatus(TeleopState[data["state"]], data["dual_arm"], data["unknown_terrain"])
    if status.state != TeleopState.SYNC and (status.dual_arm or status.unknown_terrain):
        raise ConfigError(source, "state", data["state"], "options are on only in SYNC")
    return status


def hand_loads_n(left_hand_force_world_n: object, right_hand_force_world_n: object) -> np.ndarray:
    """Downward load of each hand (N, >= 0): minus the world-z force the environment exerts.

    An object carried in the hands pushes them down, i.e. the measured force
    on the hand points along -z.
    """
    forces = np.array([np.asarray(left_hand_force_world_n, dtype=float)[2],
                       np.asarray(right_hand_force_world_n, dtype=float)[2]])  # fmt: skip
    return np.maximum(-forces, 0.0)


class ModeMachine:
    """The state machine of the module docstring; :meth:`request` never raises for a bad request."""

    def __init__(self, config: ModeConfig | None = None,
                 initial: ModeStatus | None = None) -> None:  # fmt: skip
        self.config = config or ModeConfig()
        self.status = initial or ModeStatus()

    def carrying(self, hand_loads: object | None) -> bool | None:
        """True when both hands carry a load; None when the loads are unknown or not finite."""
        if hand_loads is None:
            return None
        loads = np.asarray(hand_loads, dtype=float).reshape(-1)
        if loads.shape != (2,) or not np.all(np.isfinite(loads)):
            return None
        return bool(np.all(loads > self.config.hand_load_threshold_n))

    def decide(self, mode: int, enable: bool, hand_loads: object | None) -> ModeDecision:
        """The decision for a request, without applying it (see :meth:`request`)."""
        now = self.status
        try:
            request = ModeRequest(int(mode))
        except ValueError:
            return self._refuse(f"unknown mode {mode} (known: {[m.name for m in ModeRequest]})")
        if request in OPTIONS:
            return self._option(request, bool(enable), hand_loads)
        target = TeleopState(int(request))
        if target == now.state:
            return ModeDecision(True, f"already {target.name}", now, changed=False)
        if target != TeleopState.ESTOP and target not in _TRANSITIONS[now.state]:
            hint = " (go through HOLD or IDLE first)" if now.state == TeleopState.ESTOP else ""
            return self._refuse(f"{now.state.name} -> {target.name} is not allowed{hint}")
        after = ModeStatus(target, now.dual_arm, now.unknown_terrain)
        if target == TeleopState.IDLE:
            if now.dual_arm:
                refusal = self._carry_refusal("IDLE (drops DUAL_ARM)", hand_loads)
                if refusal:
                    return self._refuse(refusal)
            after = ModeStatus(TeleopState.IDLE, False, False)
        return ModeDecision(True, f"{target.name} from {now.state.name}", after, changed=True)

    def request(self, mode: int, enable: bool, hand_loads: object | None) -> ModeDecision:
        """Decide a ``SetTeleopMode`` request and apply it if accepted.

        Args:
            mode: a :class:`ModeRequest` value.
            enable: for DUAL_ARM / UNKNOWN_TERRAIN: on or off.
            hand_loads: (left, right) downward hand loads (N, :func:`hand_loads_n`), or
                None when unknown.

        """
        decision = self.decide(mode, enable, hand_loads)
        if decision.accepted:
            self.status = decision.status
        return decision

    # ------------------------------------------------------------------ helpers
    def _refuse(self, reason: str) -> ModeDecision:
        return ModeDecision(False, reason, self.status, changed=False)

    def _carry_refusal(self, what: str, hand_loads: object | None) -> str:
        carrying = self.carrying(hand_loads)
        if carrying is None:
            return f"{what} refused: hand loads unknown, cannot tell that nothing is carried"
        if carrying:
            loads = np.asarray(hand_loads, dtype=float)
            return (f"{what} refused: both hands carry a load ({loads[0]:.1f} N, {loads[1]:.1f} N "
                    f"> {self.config.hand_load_threshold_n:g} N); put it down first")  # fmt: skip
        return ""

    def _option(
        self, request: ModeRequest, enable: bool, hand_loads: object | None
    ) -> ModeDecision:
        now = self.status
        name = "dual_arm" if request == ModeRequest.DUAL_ARM else "unknown_terrain"
        if getattr(now, name) == enable:
            return ModeDecision(True, f"{request.name} already {'on' if enable else 'off'}", now,
                                changed=False)  # fmt: skip
        if enable and now.state != TeleopState.SYNC:
            return self._refuse(f"{request.name} can only be switched on in SYNC "
                                f"(now {now.state.name})")  # fmt: skip
        if request == ModeRequest.DUAL_ARM and not enable:
            refusal = self._carry_refusal("DUAL_ARM off", hand_loads)
            if refusal:
                return self._refuse(refusal)
        after = ModeStatus(
            now.state,
            enable if request == ModeRequest.DUAL_ARM else now.dual_arm,
            enable if request == ModeRequest.UNKNOWN_TERRAIN else now.unknown_terrain,
        )
        return ModeDecision(
            True, f"{request.name} {'on' if enable else 'off'}", after, changed=True
        )
