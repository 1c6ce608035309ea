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
stabilizer:
- mutant: tablis_teleop.core.stabilizer.command_guard.xǁCommandGuardǁ_start_hold__mutmut_7
  mutation: posture = targets_from_posture(self.robot, q_from, self._data) → posture = targets_from_posture(self.robot,
    q_from, )
  reason: targets_from_posture makes fresh data when none is passed and gives the same targets; the guard's
    only other reader of that data, _com, reruns the forward kinematics of its own q (centerOfMass(model,
    data, q, False))
- mutant: tablis_teleop.core.stabilizer.stabilizer.xǁStabilizerǁ_update_compliance__mutmut_38
  mutation: polygons[1] if planned[1] else None, → polygons[1] if (planned[1]) or True else None,
  reason: 'origins[1] is None exactly when not planned[1], and distribute_zmp reads the right polygon
    only when the right origin is not None: the extra polygon is never used'
- mutant: tablis_teleop.core.stabilizer.stabilizer.xǁStabilizerǁreset__mutmut_36
  mutation: 'self._previous_com_ref: Vec | None = None → self._previous_com_ref: Vec | None = ""'
  reason: reset() also sets _previous_com to None, so the first step() takes its 'is None' branch and
    overwrites _previous_com_ref before anything reads it (the two are always assigned together)
haptics:
- mutant: tablis_teleop.core.haptics.floor.xǁFloorOdometryǁupdate__mutmut_40
  mutation: sum(wi * g[0] for wi, g in zip(w, increments, strict=True)), → sum(wi * g[0] for wi, g in
    zip(w, increments, strict=None)),
  reason: w is built with one weight per increment, so the zipped sequences always have equal length and
    strict is never exercised
- mutant: tablis_teleop.core.haptics.floor.xǁFloorOdometryǁupdate__mutmut_60
  mutation: sum(wi * g[2] for wi, g in zip(w, increments, strict=True)), → sum(wi * g[2] for wi, g in
    zip(w, increments, strict=None)),
  reason: 'as for mutmut_40: len(w) == len(increments) by construction'
- mutant: tablis_teleop.core.haptics.shaping.x_transfer_function__mutmut_16
  mutation: b_l, a_l = signal.butter(config.order, w_low, btype="low", analog=True) → b_l, a_l = signal.butter(config.order,
    w_low, analog=True)
  reason: scipy.signal.butter's btype defaults to 'low' (scipy 1.17.1), so dropping the argument designs
    the same filter
kinematics:
- mutant: tablis_teleop.core.kinematics.whole_body_ik.x__cholesky_solve__mutmut_19
  mutation: solution, info = lapack.dpotrs(factor, rhs, lower=False) → solution, info = lapack.dpotrs(factor,
    rhs, )
  reason: lapack.dpotrs's lower defaults to 0 (scipy 1.17.1), the value passed
- mutant: tablis_teleop.core.kinematics.whole_body_ik.x__selection__mutmut_11
  mutation: return slice(0, 3) if indices.tolist() == [0, 1, 2] else indices → return slice(0, 3) if indices.tolist()
    == [0, 2, 2] else indices
  reason: row selections are sorted and duplicate-free (RowsConfig rejects duplicates), so [0, 2, 2] never
    occurs; for [0, 1, 2] the index array picks the same values the slice does, and every use only reads
    them
- mutant: tablis_teleop.core.kinematics.whole_body_ik.xǁIkTargetsǁvalidate__mutmut_18
  mutation: p = np.asarray(positions, dtype=float) if positions else np.zeros((0, 3)) → p = np.asarray(positions,
    ) if positions else np.zeros((0, 3))
  reason: 'positions are numeric arrays (Vec; IkTargets.of and FrameTarget.of build float64): for integer
    or float data the stacked array has the same shape and isfinite result with or without dtype=float,
    and the values are only checked here, not used'
- mutant: tablis_teleop.core.kinematics.zmp_reference.xǁZmpReferenceGeneratorǁreset__mutmut_6
  mutation: self._filter.reset(np.zeros(3)) → self._filter.reset(None)
  reason: 'ButterworthLowPass.reset(None) starts the next output from zeros_like(x), and the filtered
    acceleration is always (3,): the same steady state as reset(np.zeros(3))'
- mutant: tablis_teleop.core.kinematics.robot_model.x_example_robot_data_share_dir__mutmut_4
  mutation: dist = importlib.metadata.distribution("example-robot-data") → dist = importlib.metadata.distribution("EXAMPLE-ROBOT-DATA")
  reason: 'importlib.metadata matches distribution names case-insensitively (normalised, Python 3.11):
    both spellings find the same example-robot-data dist-info'
- mutant: tablis_teleop.core.kinematics.whole_body_ik.x__selection__mutmut_3
  mutation: return slice(0, 3) if indices.tolist() == [0, 1, 2] else indices → return slice(None, 3) if
    indices.tolist() == [0, 1, 2] else indices
  reason: slice(None, 3) and slice(0, 3) are the same slice
- mutant: tablis_teleop.core.kinematics.whole_body_ik.x__selection__mutmut_4
  mutation: return slice(0, 3) if indices.tolist() == [0, 1, 2] else indices → return slice(0, None) if
    indices.tolist() == [0, 1, 2] else indices
  reason: the branch runs only for the full (0, 1, 2) selection, and every array it indexes has exactly
    3 rows (the COM target's shape is checked before), so slice(0, None) selects the same rows
- mutant: tablis_teleop.core.kinematics.whole_body_ik.x_targets_from_posture__mutmut_21
  mutation: 'com = np.array(pin.centerOfMass(model, data, q, False))  # runs forward kinematics → com
    = np.array(pin.centerOfMass(model, data, q, True))  # runs forward kinematics'
  reason: computing the subtree COMs too leaves com[0], oMi and oMf bit-identical (Pinocchio 4.1 divides
    the subtree sums only after adding them to the parent; 50 random configurations checked), nothing
    reads data.com[i >= 1], and later users of the shared Data recompute the COM
- mutant: tablis_teleop.core.kinematics.whole_body_ik.xǁWholeBodyIKǁ_evaluate__mutmut_24
  mutation: 'for block, target in zip(self._blocks, self._frame_targets, strict=True): → for block, target
    in zip(self._blocks, self._frame_targets, strict=False):'
  reason: _frame_targets is created as [None] * len(blocks) and only assigned by index, so the zipped
    sequences always have equal length and strict never triggers
- mutant: tablis_teleop.core.kinematics.whole_body_ik.xǁWholeBodyIKǁ_residuals__mutmut_9
  mutation: 'for (name, is_rot, _), norm in zip(self._segments, norms.tolist(), strict=True): → for (name,
    is_rot, _), norm in zip(self._segments, norms.tolist(), ):'
  reason: norms has one entry per segment by construction (empty when there are none), so the zipped sequences
    always have equal length and strict never triggers
- mutant: tablis_teleop.core.kinematics.whole_body_ik.xǁWholeBodyIKǁ_evaluate__mutmut_23
  mutation: 'for block, target in zip(self._blocks, self._frame_targets, strict=True): → for block, target
    in zip(self._blocks, self._frame_targets, ):'
  reason: 'as for _evaluate__mutmut_24: _frame_targets is created in __init__ as [None] * len(blocks) and
    only assigned by index (_set_targets: self._frame_targets[i] = target), so the zipped sequences always
    have equal length and strict never triggers'
- mutant: tablis_teleop.core.kinematics.whole_body_ik.xǁWholeBodyIKǁ__init____mutmut_197
  mutation: self._upper = np.asarray(robot.joint_upper_rad, dtype=float) → self._upper = np.asarray(robot.joint_upper_rad,
    dtype=None)
  reason: 'RobotModel.joint_upper_rad is always a float64 array: build_robot, its only constructor, makes
    it with upper = np.array(model.upperPositionLimit[7:], dtype=float) (robot_model.py) and passes _readonly(upper);
    np.asarray of a float64 array returns that same array with dtype=float or without it'
operator:
- mutant: tablis_teleop.core.operator.replay.x__recording__mutmut_70
  mutation: poses = np.asarray([rows[i] for i in kept], dtype=np.float64).reshape(-1, len(TRACKERS), 7)
    → poses = np.asarray([rows[i] for i in kept], ).reshape(-1, len(TRACKERS), 7)
  reason: all three loaders (CSV, JSON, ROS 2 bag) hand _recording float64 rows, so np.asarray infers
    float64 without the dtype
- mutant: tablis_teleop.core.operator.tracker.xǁOperatorTrackerǁset_mode__mutmut_6
  mutation: self._synced = False → self._synced = None
  reason: '_synced is private and read only as a truth value (tracker.py: if self._synced, self._synced
    and ..., if not self._synced), where None and False act alike'
- mutant: tablis_teleop.core.operator.tracker.xǁOperatorTrackerǁreset__mutmut_8
  mutation: self._synced = False → self._synced = None
  reason: 'as for set_mode__mutmut_6: _synced is private and read only as a truth value (tracker.py: phase''s
    if self._synced, calibrate''s self._synced and ..., _advance''s if not self._synced), where None and
    False act alike; _advance sets it to True'
