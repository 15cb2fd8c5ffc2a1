# The whole-body stack of Rocchi, Mingo Hoffman, Farnioli, Tsagarakis, "A Whole-Body Stack-of-Tasks compliant
# control for the Humanoid Robot COMAN", Table I:
#   level 1: l_wrist + r_wrist + com + swing_foot  (soft priorities, betas 1.0)
#   level 2: postural (W = M(q)) + min_effort       (mixed by posture_beta)
#   constraints: joint limits (eq. 7-8), velocity limits (eq. 9-10) with allocation alpha_1 = 0.5 (eq. 11-12)
#   all lambdas 1.0.
# Read by coman_wbc.load_stack / WholeBodyIK.from_yaml; docs/wbc.md explains every field.
# Gains (lambda) are the paper's dimensionless per-tick gains: b = -(lambda / dt) e.

tasks:
  l_wrist:    {type: cartesian, frame: l_wrist, gain: 1.0, orientation_gain: 1.0}
  r_wrist:    {type: cartesian, frame: r_wrist, gain: 1.0, orientation_gain: 1.0}
  com:        {type: com, gain: 1.0}
  swing_foot: {type: cartesian, frame: r_sole, gain: 1.0, orientation_gain: 1.0}
  postural:   {type: postural, weighting: mass, gain: 1.0}          # W_2 = M(q)
  min_effort: {type: min_effort, gain: 1.0, weights: effort_limits, gradient: analytic}

stack:
  - [l_wrist, r_wrist, com, swing_foot]                 # level 1, betas 1.0
  - {posture_beta: 1.0, tasks: [postural, min_effort]}  # level 2: beta * postural + (1 - beta) * min_effort

constraints:
  # The paper anchors the stance (left) foot; the right foot is the swing_foot task of level 1.
  # Double support instead: frames [l_sole, r_sole] and deactivate swing_foot.
  - {type: contact, frames: [l_sole], gain: 1.0}   # gain: drift correction of the anchored foot
  - {type: joint_limits, gain: 1.0}
  - {type: velocity_limits, alpha: 0.5, base_linear: 1.0, base_angular: 2.0}   # joint limits from the URDF

solver:
  backend: daqp               # daqp | proxsuite | qpsolvers:<solver>  (daqp measured fastest, docs/wbc.md)
  hierarchy: daqp             # daqp: the whole stack in one DAQP hierarchical call when every level has the same
                              # bounds (alpha_1 = 1); else, and for one level, the cascade of QPs (docs/wbc.md)
  regularization: 1.0e-6      # mu in (rad/s)^-2: + mu ||qdot||^2 in every level
  chatter_damping: 1.0e-4     # + this on mu when two solutions in a row turn back (a target out of reach), doubled
  chatter_damping_max: 1.0    # at each further reversal up to this, decaying with chatter_damping_decay_s
  chatter_damping_decay_s: 1.0  # otherwise (s); 0 chatter_damping: off (docs/wbc.md)
  hierarchy_tolerance: 1.0e-5 # |A_j qdot - A_j qdot_j*| <= tol for the levels above (m/s, rad/s)
  on_failure: zero            # a cycle that cannot be solved returns qdot = 0
