# @package action
# Joint-space actions (baseline, Xie et al. 2019): residual motor angles (rad) added to the
# reference joint angles into joint PD; motor order L hip roll, hip yaw, hip pitch, knee, foot, then R.
name: joint
scale: 1.0
log_std: -1.5
frame: heading    # unused by joint PD (the task-space controller's frame; see task.yaml)
clock: null       # the clock action, an 11th output setting the phase rate (see task.yaml); null = the paper
