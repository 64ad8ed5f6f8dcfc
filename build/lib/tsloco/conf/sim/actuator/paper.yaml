# @package sim.actuator
# The authors' actuator model (cassie-mujoco-sim; tsloco/sim/actuator.py), composed into every
# conf/sim variant as sim.actuator.
delay_ticks: 6     # torque delay in 2 kHz ticks (authors' simulator: 3 ms)
speed_limit: true  # per-motor torque–speed curve tlim = 2 τmax (1 − |ω|/ωmax)
