# @package sim
# Cassie on a plane (training and evaluation).
defaults:
  - _self_            # first: the keys keep their order (name, weld_*, actuator)
  - actuator: paper   # sim.actuator: conf/sim/actuator/paper.yaml
name: floor
weld_height: null   # pelvis height held by the weld (m); null = variant default
weld_solref: [0.001, 1.0]  # weld stiffness (time constant s, damping ratio); 2 ticks is the stiffest stable
floor_friction: null  # the ground's sliding friction for every contact with it; null = the MJCF's (1.0)
