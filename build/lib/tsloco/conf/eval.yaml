# python -m tsloco.eval [overrides]: evaluation rollouts -> rollouts.parquet, rollout.rrd, eval.yaml
# (README "Evaluation"). Composes conf/train.yaml: its groups (action, gains, reward,
# reference, ppo, sim) and env node are what policy=zero uses without a checkpoint; with
# checkpoint=<run> the run's own .hydra/config.yaml replaces them, except sim, seed and workers.
defaults:
  - train
  - _self_

checkpoint: null    # a training run directory (its checkpoints/latest.pt) or a checkpoint .pt file
policy: checkpoint  # checkpoint | zero (all residuals 0: the controller following the references alone)
speeds: [0.5, 1.0]  # commanded forward speeds (m/s); `episodes` episodes at each
seconds: 5.0        # per episode (may exceed a training episode); ends earlier at a fall
episodes: 1         # per speed; initial phase and base velocity drawn as in training (seeded)
seed: 0
rate: policy        # policy: one row per 40 Hz policy step | control: one row per 2 kHz tick
phase: null         # initial gait phase in [0, 1); null = random per episode
init_noise: true    # random initial base velocity (env.init_base_vel_std); false = the reference's
init_joint_vel: null  # initial joint velocities: null = as the run was trained (env.init_joint_vel); reference | zero
stochastic: false   # sample the Gaussian policy instead of using its mean (tanh of the MLP)
tag: null           # eval directory name under <run>/eval/; null = it<iteration>_<policy>_<sim>_<time>
workers: 1          # threads stepping the simulations (one per episode); null = all cores

log:
  rerun: true       # write rollout.rrd
  rerun_hz: 200     # 3D frames per second in rollout.rrd (2000 = every 2 kHz tick)
  progress: true    # tqdm bar over the policy steps

hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d_%H-%M-%S}_${policy}_${sim.name}
  job:
    name: eval
    chdir: false
