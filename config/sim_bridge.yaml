# sim_bridge parameters (docs/interfaces.md: topics and the stepping protocol). Ranges are in each
# parameter's descriptor; mode, the timeouts, pace_lead_s, clock_every_steps, max_catchup_steps and rtf_log_period_s can
# also be changed while running.
sim_bridge:
  ros__parameters:
    mode: paced               # paced: wall-clock pace, robot time waits for the live limbs (a slow host slows it)
                              # realtime: wall-clock pace whatever the limbs do | lockstep: each step waits for them
    pace_lead_s: 0.003        # paced: robot time at most this far ahead of any live limb's latest command
    limb_dead_after_s: 0.5    # paced: a limb silent this long (wall) no longer holds robot time (the watchdog damps it)
    lockstep_timeout_s: 0.05  # lockstep: longest wall-time wait for the live limbs' commands of a step
    watchdog_timeout_s: 0.02  # sim time without a command after which a limb gets damping only
    clock_every_steps: 10     # /clock every 10 steps (100 Hz of sim time)
    max_catchup_steps: 5      # realtime: most steps taken at once when behind (limbs answer between batches); more lag is dropped
    rtf_log_period_s: 5.0     # wall time between real-time factor log lines
    duration_s: 0.0           # exit cleanly after this much sim time; 0 = run forever
    initial_posture: home     # the SRDF's homing posture, standing on flat ground
    viewer: false             # MuJoCo viewer (needs a display)
    video: ""                 # MP4 path; "" = no video
    video_fps: 30
