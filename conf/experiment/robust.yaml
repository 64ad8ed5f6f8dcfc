# @package _global_
# The robust recipe: one fine-tune of a shipped policy, the same for both action spaces
# (docs/evaluation.md, "Robust policies"). What the hand-made chain of pretrained:task_robust_chain
# learned, from its first iteration on:
#   - randomize=robust: drawn masses, damping, friction and actuator delay; pushes up to 300 N,
#     the first in 0.5-1.5 s, then one every second; sensor noise and a 0-10 ms late observation;
#   - the Adam step matched to the action's sigma: 1e-4 at task space's log sigma -2.5 (the chain's),
#     2.72e-4 at joint space's -1.5 (tsloco/resolvers.py), constant;
#   - the start from the reference's joint velocities, the left-right mirror loss, and the
#     x-velocity reward's weight 0.4 (a 0.15 m/s miss costs 2.7x the paper's).
#   python -m tsloco.train +experiment=robust action=task resume=pretrained:task fork=runs/robust_task_s0
#   python -m tsloco.train +experiment=robust action=joint resume=pretrained:joint fork=runs/robust_joint_s0
# Stop when the sweep's survival (analysis/robustness_curve.py) has not improved over 0.5 M samples
# while the walking bar holds, or at train.iterations (8.04 M samples).
defaults:
  - override /randomize: robust
ppo:
  learning_rate: ${tsloco.sigma_step:1.0e-4,-2.5}
  learning_rate_steps: []
  mirror_loss_coeff: 0.5
env:
  init_joint_vel: reference
  workers: 1                   # one core per run: two runs side by side on a 2-core machine
reward:
  weights:
    base_xvel: 0.4
train:
  iterations: 1600             # more iterations on top of the parent's: 8.04 M samples
  save_interval: 10
experiment_name: robust        # names the run directory
experiment_spaces: [task, joint]  # the action spaces this recipe is for (analysis/ablations.py)
hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d_%H-%M-%S}_${experiment_name}_${action.name}_s${seed}
