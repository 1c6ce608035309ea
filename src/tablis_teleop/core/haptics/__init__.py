"""Pure haptics of the TABLIS master (thesis ch. 4-5).

* :mod:`.model` — the master device for the core (Pinocchio, fixed base) and its kinematics;
* :mod:`.terms` — every torque / force term of Eq 5.1 as a clipped PD function;
* :mod:`.shaping` — the three-band frequency shaping of the fed-back force (5.4);
* :mod:`.feedback` — f_slave: validation, shaping, fade-out of stale feedback;
* :mod:`.floor` — virtual floor stance detection, floor heights, walking odometry;
* :mod:`.thermal` — motor winding temperature and torque derating (4.6);
* :mod:`.controller` — Eq 5.1 composed, one 1 kHz cycle per call;
* :mod:`.types` — master state, thermal state and virtual-operator state data.
"""
