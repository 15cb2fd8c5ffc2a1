# Joint impedance of COMAN, one node per limb (impedance_node); each node takes its own limb's joints.
# Units: stiffness N m/rad, damping N m s/rad, forces N, times s (robot time). Where the values come
# from and why they are stable with a 1 ms step and one step of delay: docs/impedance.md.
/**:
  ros__parameters:
    gravity_compensation: true
    contact_force_threshold: 40.0   # an ankle F_z above this puts the foot in stance
    contact_force_hysteresis: 20.0  # ... and it leaves stance below threshold - hysteresis
    setpoint_timeout: 0.1           # no /cartesian/solution for this long: hold q_d, qdot_d = 0
    solution_blend_s: 0.5           # the first solution after a (re)start is blended in from the held posture
    gain_ramp_s: 0.5                # every gain change is ramped over this robot time
    gain_scale: 1.0                 # limb-wide: stiffness x s, damping x sqrt(s)
    gain_profile: nominal           # nominal | stiff | soft (config/impedance_profiles.yaml), switchable online
    stiffness:
      # waist
      WaistLat: 400.0
      WaistSag: 400.0
      WaistYaw: 400.0
      # right_leg
      RHipSag: 500.0
      RHipLat: 500.0
      RHipYaw: 500.0
      RKneeSag: 500.0
      RAnkLat: 500.0
      RAnkSag: 500.0
      # left_leg
      LHipSag: 500.0
      LHipLat: 500.0
      LHipYaw: 500.0
      LKneeSag: 500.0
      LAnkLat: 500.0
      LAnkSag: 500.0
      # right_arm
      RShSag: 150.0
      RShLat: 150.0
      RShYaw: 150.0
      RElbj: 150.0
      RForearmPlate: 15.0
      RWrj1: 15.0
      RWrj2: 15.0
      # left_arm
      LShSag: 150.0
      LShLat: 150.0
      LShYaw: 150.0
      LElbj: 150.0
      LForearmPlate: 15.0
      LWrj1: 15.0
      LWrj2: 15.0
    damping:
      # waist
      WaistLat: 4.0
      WaistSag: 4.0
      WaistYaw: 4.0
      # right_leg
      RHipSag: 5.0
      RHipLat: 5.0
      RHipYaw: 5.0
      RKneeSag: 5.0
      RAnkLat: 5.0
      RAnkSag: 5.0
      # left_leg
      LHipSag: 5.0
      LHipLat: 5.0
      LHipYaw: 5.0
      LKneeSag: 5.0
      LAnkLat: 5.0
      LAnkSag: 5.0
      # right_arm
      RShSag: 2.0
      RShLat: 2.0
      RShYaw: 2.0
      RElbj: 2.0
      RForearmPlate: 0.3
      RWrj1: 0.3
      RWrj2: 0.3
      # left_arm
      LShSag: 2.0
      LShLat: 2.0
      LShYaw: 2.0
      LElbj: 2.0
      LForearmPlate: 0.3
      LWrj1: 0.3
      LWrj2: 0.3
