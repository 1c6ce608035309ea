"""The TABLIS controller stage: joint state of t -> torque command of t (thesis Eq 5.1).

One cycle per joint-state sample of the master sim (1 kHz). The slave's limb
wrenches and floor heights of the cycle are the newest the link delivered by
t (or None); a sample not seen before is pushed into the controller as
arrived at t (its age by the stamps is the link delay; staleness counts from
arrivals). An unusable joint state is answered with the controller's safe
fallback (the last gravity compensation), so the sim always gets the torque
of its step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics.controller import HapticController, HapticOutput
from tablis_teleop.core.lockstep import NS_PER_S, cycle_dt_s
from tablis_teleop.core.types import FloorHeights, LimbWrenches


@dataclass(frozen=True)
class HapticStageOutput:
    """One cycle: the torque (N m), the controller output (None on fallback), rejections."""

    tau_nm: np.ndarray
    out: HapticOutput | None
    state_rejection: InputRejected | None = None
    feedback_rejection: InputRejected | None = None
    floor_rejection: InputRejected | None = None


class HapticStage:
    """:class:`HapticController` run once per joint state (module doc)."""

    def __init__(self, controller: HapticController, period_ns: int,
                 max_dt_periods: float = 5.0) -> None:  # fmt: skip
        self.controller = controller
        self.period_ns = period_ns
        self.max_dt_periods = max_dt_periods
        self.last_ns: int | None = None
        self._wrench_stamp_ns: int | None = None
        self._floor_stamp_ns: int | None = None

    def cycle(
        self,
        t_ns: int,
        q_rad: np.ndarray | None,
        v_radps: np.ndarray | None,
        wrenches: LimbWrenches | None = None,
        floors: FloorHeights | None = None,
        dual_arm: bool = False,
        state_rejection: InputRejected | None = None,
        estop: bool = False,
    ) -> HapticStageOutput:
        """Run the cycle at ``t_ns`` (``state_rejection``: the caller could not read q, v).

        ``estop``: the teleoperation mode is ESTOP (the master goes limp but damped).
        """
        t_s = t_ns / NS_PER_S
        feedback_rejection = floor_rejection = None
        if wrenches is not None and wrenches.stamp_ns != self._wrench_stamp_ns:
            self._wrench_stamp_ns = wrenches.stamp_ns
            try:
                self.controller.set_slave_wrenches(wrenches, arrival_s=t_s)
            except InputRejected as exc:
                feedback_rejection = exc
        if floors is not None and floors.stamp_ns != self._floor_stamp_ns:
            self._floor_stamp_ns = floors.stamp_ns
            try:
                self.controller.set_floor_heights(floors)
            except InputRejected as exc:
                floor_rejection = exc
        self.controller.set_dual_arm(dual_arm)
        self.controller.set_estop(estop)
        dt_s = cycle_dt_s(t_ns, self.last_ns, self.period_ns, self.max_dt_periods)
        if state_rejection is None:
            try:
                out = self.controller.step(t_s, dt_s, q_rad, v_radps)
            except InputRejected as exc:
                state_rejection = exc
        if state_rejection is not None:
            tau = self.controller.fallback_torque()
            return HapticStageOutput(tau, None, state_rejection, feedback_rejection,
                                     floor_rejection)  # fmt: skip
        self.last_ns = t_ns
        return HapticStageOutput(out.tau_total_nm, out, None, feedback_rejection,
                                 floor_rejection)  # fmt: skip
