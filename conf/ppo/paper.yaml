# @package ppo
# The paper's PPO settings (Duan et al. 2021, "PPO hyperparameters").
samples_per_iteration: 5000   # steps per env = ceil(5000 / env.num_envs)
minibatch_size: 1024          # mini-batches = round(samples / 1024) = 5
epochs: 8
learning_rate: 1.0e-4         # Adam
schedule: fixed               # rsl-rl's default 'adaptive' would move the rate off 1e-4
learning_rate_steps: []       # [[samples, Adam step], ...]: that step from the first iteration starting with
                              # at least that many samples collected (schedule: fixed); [] = constant
desired_kl: 0.01              # only used by schedule: adaptive
gamma: 0.99
lam: 0.95                     # GAE lambda (not given by the paper; rsl-rl's default)
clip: 0.2
max_grad_norm: 0.05
entropy_coef: 0.0             # the action sigma is fixed, so entropy carries no gradient
value_loss_coef: 1.0
hidden_dims: [256]            # one hidden layer, actor and critic
activation: relu
obs_normalization: true       # running mean/std of the 47 observations (tsloco's choice; the paper is silent)
mirror_loss_coeff: 0.0        # left-right mirror loss (tsloco's option, rsl-rl's symmetry extension,
                              # tsloco/env/mirror.py): coeff * |pi(mirror o) - mirror pi(o)|^2; 0 = none (the paper)
mirror_augment: false         # also learn from every sample's mirror image (symmetry data augmentation)
