"""Left–right mirror symmetry of the observation and the actions (``ppo.mirror_loss_coeff``).

Cassie and the floor are symmetric under the reflection y → −y of the world (the x–z
plane), and the reference gait is too, half a cycle apart (left lift-off at phase 0, right
lift-off at 0.5). A state's mirror image is therefore a state of the same task: a policy
that acts well in one should act as the mirror image in the other. The map is linear: a
permutation with signs, in the observation's layout (:data:`tsloco.env.observation.OBS_LAYOUT`)
and each action space's:

- base linear velocity (world, a vector): (x, −y, z); angular velocity (pelvis frame, a
  pseudovector): (−x, y, −z); quaternion (w, x, y, z) → (w, −x, y, −z);
- motors and passive joints: left ↔ right, with hip roll and hip yaw negated (their
  ranges in the model are mirror images: left roll −15°…22.5°, right −22.5°…15°);
- feet in the heading frame: left ↔ right, y negated;
- phase + 0.5, so (sin, cos) → (−sin, −cos);
- task actions (L x y z, R x y z, L yaw, L foot, R yaw, R foot): left ↔ right, y and yaw
  negated; joint actions: as the motors; the clock action (a phase rate) is its own mirror.

tests/test_mirror.py checks the map against the simulator: a robot started at phase
p + 0.5 and driven by the mirrored actions observes the mirror of a robot started at p.

Used by rsl-rl's symmetry extension (Mittal et al., ICRA 2024): :func:`augment` is its
``data_augmentation_func``; the mirror loss penalizes ‖π(mirror(o)) − mirror(π(o))‖².
"""

from __future__ import annotations

import numpy as np
import torch

from tsloco.env.observation import OBS_DIM, OBS_SLICES
from tsloco.robot.state import MOTOR_JOINTS, PASSIVE_JOINTS

_NEGATED_JOINTS = ("hip-roll", "hip-yaw")  # odd under y -> -y; pitch, knee, shin, tarsus, foot are even


def _leg_swap(joints, negated=_NEGATED_JOINTS):
    """(permutation, sign) of a left-then-right block of per-leg joints."""
    n = len(joints)
    perm = np.r_[np.arange(n, 2 * n), np.arange(n)]
    sign = np.array([-1.0 if j in negated else 1.0 for j in joints] * 2)
    return perm, sign


def _obs_map():
    perm, sign = np.arange(OBS_DIM), np.ones(OBS_DIM)

    def put(name, p, s):
        sl = OBS_SLICES[name]
        perm[sl] = sl.start + np.asarray(p)
        sign[sl] = s

    put("base_linvel", [0, 1, 2], [1, -1, 1])
    put("base_angvel", [0, 1, 2], [-1, 1, -1])
    put("base_quat", [0, 1, 2, 3], [1, -1, 1, -1])
    for name, joints in (("motor_pos", MOTOR_JOINTS), ("motor_vel", MOTOR_JOINTS),
                         ("passive_pos", PASSIVE_JOINTS), ("passive_vel", PASSIVE_JOINTS)):
        put(name, *_leg_swap(joints))
    put("feet_pos", [3, 4, 5, 0, 1, 2], [1, -1, 1] * 2)
    put("phase_sin_cos", [0, 1], [-1, -1])
    return perm, sign


OBS_PERM, OBS_SIGN = _obs_map()


def action_map(action: str, num_actions: int):
    """(permutation, sign) of an action vector of ``action`` space (task, task_ik, joint),
    10 residuals plus the clock output when ``num_actions`` is 11."""
    if action in ("task", "task_ik"):
        perm = np.array([3, 4, 5, 0, 1, 2, 8, 9, 6, 7])
        sign = np.array([1, -1, 1, 1, -1, 1, -1, 1, -1, 1], dtype=float)
    elif action == "joint":
        perm, sign = _leg_swap(MOTOR_JOINTS)
    else:
        raise ValueError(f"unknown action space {action!r}; valid: task, task_ik, joint")
    if num_actions == 11:  # the clock action: a phase rate, the same for the mirror image
        perm, sign = np.r_[perm, 10], np.r_[sign, 1.0]
    elif num_actions != 10:
        raise ValueError(f"a {action} policy has 10 or 11 outputs, got {num_actions}")
    return perm, sign


def mirror(x, perm, sign):
    """``x[..., perm] * sign`` for numpy arrays and torch tensors."""
    if isinstance(x, torch.Tensor):
        return x[..., torch.as_tensor(perm)] * torch.as_tensor(sign, dtype=x.dtype)
    return np.asarray(x)[..., perm] * sign


def mirror_obs(obs):
    return mirror(obs, OBS_PERM, OBS_SIGN)


def augment(env, obs=None, actions=None):
    """rsl-rl's ``data_augmentation_func``: each batch followed by its mirror image
    (observations: every group of the TensorDict; actions: ``env``'s action space)."""
    if obs is not None:
        obs = torch.cat([obs, obs.apply(mirror_obs)], dim=0)
    if actions is not None:
        perm, sign = action_map(env.action, actions.shape[-1])
        actions = torch.cat([actions, mirror(actions, perm, sign)], dim=0)
    return obs, actions
