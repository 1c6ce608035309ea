# Surviving mutants of `teleop bench mutation` that no test can kill: each behaves
# exactly as the code does (the reason says why). The bench counts a survivor listed
# here as "equivalent" only while its mutation is the one written here; when the
# function changes, mutmut numbers its mutants anew and the entry must be re-checked.
# The tests that kill the other survivors are tests/unit/core/*/test_*_mutants.py.
balance:
- mutant: tablis_teleop.core.balance.assist.xǁBalanceAssistǁ_hold_swing_step__mutmut_10
  mutation: if old_hull.worst_plane(a) <= 0.0 → if (old_hull.worst_plane(a) <= 0.0) and False
  reason: an anchor inside the old hull (worst_plane <= 0) has signed_distance equal to that value, so
    the other branch, max(0, signed_distance) + tol, also gives tol; a degenerate hull (worst_plane =
    inf) takes that branch in both versions
- mutant: tablis_teleop.core.balance.assist.xǁBalanceAssistǁ_assemble_output__mutmut_60
  mutation: head=Pose(np.array(head[0], dtype=float), np.array(head[1])), → head=Pose(np.array(head[0],
    dtype=None), np.array(head[1])),
  reason: head[0] is always float data (a tuple of Python floats, a float64 array or the previous output's
    float64 position), from which numpy infers float64 without dtype=float
- mutant: tablis_teleop.core.balance.com_limiter.xǁComLimiterǁ__init____mutmut_30
  mutation: self._initialised = False → self._initialised = None
  reason: _initialised is only read as a truth value (not self._initialised, ... and self._initialised);
    None and False are both falsy, and reset() sets True
- mutant: tablis_teleop.core.balance.swing_foot.xǁSwingFootStateMachineǁ__init____mutmut_8
  mutation: 'self._zmp_trigger_s = [0.0, 0.0]  # how long the ZMP trigger of each foot has held → self._zmp_trigger_s
    = [1.0, 0.0]  # how long the ZMP trigger of each foot has held'
  reason: 'the right foot''s ZMP-trigger timer is only read for a foot in SWING or LANDING, which it can
    only enter after a supporting cycle of decide(), and that cycle sets it to 0.0 (reset() zeroes it
    too): the initial value is never read'
- mutant: tablis_teleop.core.balance.support_region.x_convex_hull_xy__mutmut_23
  mutation: 'if pts.shape[0] > _SMALL_HULL_POINTS: → if pts.shape[1] > _SMALL_HULL_POINTS:'
  reason: every point set then goes to the exact monotone chain instead of scipy's qhull, which returns
    the same counter-clockwise hull with collinear points dropped; only the (unspecified) start vertex,
    points collinear to ~1e-16 m and speed differ
