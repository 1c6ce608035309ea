"""One cycle of each pipeline stage, exactly as the nodes and the one-process loops run it.

A stage wraps a core (the tracker, the balance assist, the IK/smoother, the
stabilizer, the floor-height detector, the TABLIS controller) with the
per-cycle bookkeeping that used to live twice, in a node and in a loop of
``sim/``, and drift: the ``dt`` of a cycle (:func:`~tablis_teleop.core.lockstep.cycle_dt_s`),
what is published when an input is rejected (the last output, restamped:
lockstep consumers get an answer for every cycle), and which optional inputs
a cycle takes. Which *sample* of each input a cycle consumes is the
:class:`~tablis_teleop.core.lockstep.Inbox`'s business; a stage gets the
chosen samples as plain values (None when there is none).

Stages are pure like the rest of ``core``: stamps in, values out, no clocks.
"""
