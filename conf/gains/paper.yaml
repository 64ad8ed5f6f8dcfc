# @package gains
# The paper's gains (Duan et al. 2021, "Task-space controller"; joint baseline: Xie et al. 2019).
# Task-space axes: forward, lateral, vertical of the heading frame.
kp_swing: [300.0, 150.0, 400.0]    # s^-2   (scaled by Lambda: acceleration gains)
kd_swing: [10.0, 3.0, 10.0]        # s^-1
xd_ref_swing: 0.0                  # swing damping K_D (w xd_ref - xd): paper 0 ("K_D (0 - xd)"); 1 = toward the reference velocity
kp_stance: [300.0, 150.0, 400.0]   # N/m
kd_stance: [10.0, 3.0, 10.0]       # N s/m
kp_orient: [100.0, 50.0]           # N m/rad     {hip yaw, foot pitch}
kd_orient: [10.0, 5.0]             # N m s/rad
orient_neutral: [0.0, -1.5968]     # rad: hip yaw 0, foot motor at the authors' standing pose
orient_target: neutral             # theta_ref of that PD: neutral (paper: the constant angles above) or reference (the library's IK angles, q_motor)
kp_joint: [100.0, 100.0, 88.0, 96.0, 50.0]   # joint-space baseline per leg: roll, yaw, pitch, knee, foot
kd_joint: [10.0, 10.0, 8.0, 9.6, 5.0]
