# @package sim
# Pelvis welded in the air, feet free: controller tests, as OSU does on hardware.
name: hung
weld_height: 1.5   # pelvis height held by the weld (m); null = variant default
weld_solref: [0.001, 1.0]  # weld stiffness (time constant s, damping ratio); 2 ticks is the stiffest stable
actuator:
  delay_ticks: 6     # torque delay in 2 kHz ticks (authors' simulator: 3 ms)
  speed_limit: true  # per-motor torque–speed curve tlim = 2 τmax (1 − |ω|/ωmax)
