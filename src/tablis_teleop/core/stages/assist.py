"""The balance-assist stage: operator targets of t -> dynamically feasible targets of t.

Inputs of the cycle at ``t`` (thesis Fig 3.2, flow steps 1-4): the operator's
targets stamped t, the smoothed ZMP reference of the IK/smoother's previous
command (t - P), the stabilizer's measured ZMP of the previous cycle (in the
assist's world: sole wrenches at the commanded soles), the foot contacts of
the sensor sample of t and, when the graph has a floor-height detector, the
floor heights of t. A rejected input repeats the last assisted targets with
the new stamp (nothing before the first good one).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from tablis_teleop.core.balance.assist import BalanceAssist, BalanceConfig, MeasuredContacts
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.lockstep import NS_PER_S, cycle_dt_s
from tablis_teleop.core.types import FloorHeights, WholeBodyTargets


@dataclass(frozen=True)
class AssistOutput:
    """One cycle: assisted targets (None before any good input), state, rejection."""

    targets: WholeBodyTargets | None
    state: object | None  # BalanceStateData of the cycle; None when held
    rejection: InputRejected | None = None


def measured_contacts(
    contacts: tuple[bool, bool] | None, floors: FloorHeights | None
) -> MeasuredContacts | None:
    """Assist contact input from the (left, right) sensor contacts and floor heights."""
    if contacts is None and floors is None:
        return None
    left, right = contacts if contacts is not None else (True, True)
    return MeasuredContacts(
        right_in_contact=bool(right),
        left_in_contact=bool(left),
        right_floor_height_m=float(floors.right_floor_height_m) if floors else 0.0,
        left_floor_height_m=float(floors.left_floor_height_m) if floors else 0.0,
    )


class AssistStage:
    """:class:`BalanceAssist` run once per control period (module doc)."""

    def __init__(self, config: BalanceConfig, period_ns: int, limit_mode: str = "dcm_ccm_lpf",
                 unknown_terrain: bool = False) -> None:  # fmt: skip
        self.assist = BalanceAssist(config)
        self.assist.set_limit_mode(limit_mode)
        self.assist.set_unknown_terrain_mode(unknown_terrain or config.unknown_terrain_mode)
        self.period_ns = period_ns
        self.last_ns: int | None = None
        self.last_output: WholeBodyTargets | None = None
        self.rejected = 0

    def cycle(
        self,
        t_ns: int,
        targets: WholeBodyTargets,
        zmp_ref_m: np.ndarray | None,
        measured_zmp_m: np.ndarray | None,
        contacts: tuple[bool, bool] | None,
        floors: FloorHeights | None = None,
    ) -> AssistOutput:
        """Run the cycle at ``t_ns`` (inputs as in the module doc)."""
        dt_s = cycle_dt_s(t_ns, self.last_ns, self.period_ns)
        try:
            assisted, state = self.assist.step(
                t_ns / NS_PER_S, dt_s, targets, zmp_ref_m, measured_zmp_m,
                measured_contacts(contacts, floors),
            )  # fmt: skip
        except InputRejected as exc:
            self.rejected += 1
            self.last_ns = t_ns
            held = None
            if self.last_output is not None:
                held = replace(self.last_output, stamp_ns=t_ns, trace=targets.trace)
                self.last_output = held
            return AssistOutput(held, None, exc)
        self.last_ns = t_ns
        out = replace(assisted, stamp_ns=t_ns, trace=targets.trace)
        self.last_output = out
        return AssistOutput(out, state)

    def cycle_without_input(
        self, t_ns: int, zmp_ref_m, measured_zmp_m, contacts, floors=None
    ) -> AssistOutput:
        """A realtime watchdog cycle without a fresh operator sample (safe stance)."""
        dt_s = cycle_dt_s(t_ns, self.last_ns, self.period_ns)
        try:
            assisted, state = self.assist.step_without_input(
                t_ns / NS_PER_S, dt_s, zmp_ref_m, measured_zmp_m,
                measured_contacts(contacts, floors),
            )  # fmt: skip
        except InputRejected as exc:
            return AssistOutput(None, None, exc)
        self.last_ns = t_ns
        out = replace(assisted, stamp_ns=t_ns, trace=())
        self.last_output = out
        return AssistOutput(out, state)
