"""MuJoCo simulation of COMAN standing in for the hardware: joint states, IMU, F/T, limb torque commands."""
