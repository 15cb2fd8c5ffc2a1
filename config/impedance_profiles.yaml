# Gain profiles of the impedance nodes: `ros2 param set /impedance/<limb> gain_profile stiff` switches one limb
# online (ramped over gain_ramp_s). Per profile and limb, factors on that limb's nominal gains
# (config/impedance.yaml): stiffness x `stiffness`, damping x `damping`. damping = sqrt(stiffness) keeps each
# joint's damping ratio. Every result must stay inside the joint's stability range (docs/impedance.md), else the
# switch is rejected with the reason.
profiles:
  nominal:
    waist:     {stiffness: 1.0, damping: 1.0}
    right_leg: {stiffness: 1.0, damping: 1.0}
    left_leg:  {stiffness: 1.0, damping: 1.0}
    right_arm: {stiffness: 1.0, damping: 1.0}
    left_arm:  {stiffness: 1.0, damping: 1.0}
  stiff:       # legs 1250, waist 1000, shoulders/elbows 600, forearm/wrists 60 N m/rad
    waist:     {stiffness: 2.5, damping: 1.58}
    right_leg: {stiffness: 2.5, damping: 1.58}
    left_leg:  {stiffness: 2.5, damping: 1.58}
    right_arm: {stiffness: 4.0, damping: 2.0}
    left_arm:  {stiffness: 4.0, damping: 2.0}
  soft:        # legs 250, waist 200, shoulders/elbows 30, forearm/wrists 3 N m/rad
    waist:     {stiffness: 0.5, damping: 0.71}
    right_leg: {stiffness: 0.5, damping: 0.71}
    left_leg:  {stiffness: 0.5, damping: 0.71}
    right_arm: {stiffness: 0.2, damping: 0.45}
    left_arm:  {stiffness: 0.2, damping: 0.45}
