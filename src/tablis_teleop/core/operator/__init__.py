"""Operator side of the unilateral system (thesis 3.6): motions, recordings, retargeting.

* :mod:`.sample`: one operator measurement (six tracker poses, two sole forces).
* :mod:`.source`: the source interface polled each cycle, and its factory.
* :mod:`.scenarios`: named, parameterised operator-motion generators.
* :mod:`.replay`: recorded tracker files (CSV, MCAP) and their playback.
* :mod:`.tracker`: per-cycle operator → robot targets (retargeting, swap and
  teleport guards, contact intent, countdown, calibration, dropout hold).
"""
