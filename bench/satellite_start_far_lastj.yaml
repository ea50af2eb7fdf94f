# bench/satellite_start_far.yaml (a 113 deg rotation inside config/regions/satellite.yaml) with
# the real-time fault recipe of docs/faults.md: the plant's actuator timeout at 5 controller
# periods (5 ms) and the controller's resume_phase last_j (the dither winds down in a J gap and
# resumes at the last J's phase). Meant with every node on SCHED_FIFO (fault_matrix.py /
# escvs-run --sched-priority): without it, commands late by more than 5 ms are common under load
# and the short timeout zeroes them.
satellite_sim:
  ros__parameters:
    q0: [0.3, -0.6, 0.5, 0.55]
    command_timeout_s: 0.005
escvs_controller:
  ros__parameters:
    resume_phase: last_j
