# @package action
# Joint-space actions (baseline, Xie et al. 2019): residual motor angles (rad) added to the
# reference joint angles into joint PD; motor order L hip roll, hip yaw, hip pitch, knee, foot, then R.
name: joint
scale: 1.0
log_std: -1.5
frame: heading    # unused by joint PD (the task-space controller's frame; see task.yaml)
# The clock action (tsloco's option; null = the paper's 10 actions): with a number c in (0, 1) the
# policy has an 11th output a_c in [-1, 1] that sets the phase rate of its step,
# dphase/dt = (1 + c * a_c) / T(v_cmd) (PMTG, Iscen et al. 2018). `resume=... action.clock=c`
# widens a 10-output policy with a zero row (the same gait at first).
clock: null
