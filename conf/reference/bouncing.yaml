# @package reference
# The bouncing spring-mass library (docs/references.md): the authors' CoM excursion per speed
# (0.84–0.92 m at 0 m/s ... 0.80–0.85 at 2.0) and mid-stance unloading, prescribed in the optimizer.
# Passed as keyword arguments to tsloco.references.load_library(**cfg.reference).
library: bouncing   # packaged library: default (effort-minimal gaits) | bouncing (the authors' bounce)
path: null          # library .npz; null = the packaged library's file (tsloco/data/references_bouncing.npz)
                    # (rebuild it with `python -m tsloco.references build --library bouncing`)
phi_ramp: 0.075     # width of φ's linear ramps, fraction of the gait cycle, centred on each
                    # touchdown and lift-off (0.075 = 20 % of a 0.3 s swing, authors' newer code)
swing_height: 0.15  # swing-foot apex above the ground (m, the paper's clearance); a value other
                    # than the file's (0.15) raises the swing curves and re-solves the joint
                    # references by IK at load (about 10 s)
robot_mass: null    # kg used to scale F_ref (stored ÷ body weight); null = the MuJoCo model's
                    # total mass (33.3 kg), so F_ref always balances the simulated robot's weight
