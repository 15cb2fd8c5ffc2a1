# Parameters of wbc_node (the whole-body IK). Every one is changeable online (ros2 param set /wbc <name> <value>)
# except stack_file, backend and hierarchy; ranges are in the node's parameter descriptors.
# The stack itself (tasks, levels, constraints, solver settings) is config/wbc_stack.yaml: the paper's Table I.
/**:
  ros__parameters:
    rate: 250.0                  # IK ticks per second of robot time
    backend: daqp                # daqp (measured fastest, docs/wbc.md) | proxsuite | qpsolvers:<solver>
    hierarchy: daqp              # daqp: one DAQP hierarchical call (with alpha_1 = 1) | cascade: one QP per level
    posture_beta: 1.0            # the paper's beta_2: 1 = pure postural; lower mixes in minimum effort
    posture_beta_ramp_s: 0.5     # a change of posture_beta is ramped in over this robot time (0: a step)
    swing_foot: none             # none = double support; l_sole / r_sole: that foot is a task, the other the stance
    alpha_1: 0.5                 # velocity allocation: level 1 gets 50 % of the velocity limits (Table I)
    seed_timeout_s: 1.0          # wait this long for the limbs' setpoints before seeding from /joint_states
    velocity_timeout_s: 0.1      # a velocity_reference is valid this long
    monitor_rate: 50.0           # current_reference / task_error / com_position
    # reference filter (ruckig): how fast a far reference is approached
    max_linear_velocity: 0.2
    max_linear_acceleration: 1.0
    max_angular_velocity: 1.0
    max_angular_acceleration: 4.0
    max_com_velocity: 0.1
    max_com_acceleration: 0.5
    # per-task gains (per tick, Table I: all 1.0), soft-priority weights of level 1 (betas 1.0)
    l_wrist:    {lambda: 1.0, weight: 1.0, active: true}
    r_wrist:    {lambda: 1.0, weight: 1.0, active: true}
    com:        {lambda: 1.0, weight: 1.0, active: true}
    swing_foot: {lambda: 1.0, weight: 1.0, active: false}
    postural:   {lambda: 1.0, active: true}
    min_effort: {lambda: 1.0, active: true}
