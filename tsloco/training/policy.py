"""The paper's policy head: a tanh-bounded Gaussian mean with a fixed log σ.

Paper, "RL problem": the policy's output layer uses tanh so actions are bounded;
the critic is unbounded. rsl-rl's ``MLPModel`` has no tanh option, so the
distribution applies it: mean = tanh(MLP(obs)), σ = exp(log σ) fixed (−2.5 task,
−1.5 joint). Deterministic/exported outputs are tanh(MLP(obs)) too.
"""

from __future__ import annotations

import torch
from rsl_rl.modules.distribution import GaussianDistribution
from torch import nn


class TanhGaussianDistribution(GaussianDistribution):
    def update(self, mlp_output: torch.Tensor) -> None:
        super().update(torch.tanh(mlp_output))

    def deterministic_output(self, mlp_output: torch.Tensor) -> torch.Tensor:
        return torch.tanh(mlp_output)

    def as_deterministic_output_module(self) -> nn.Module:
        return nn.Tanh()


def widen_actions(state: dict, actor: nn.Module, optimizer: torch.optim.Optimizer) -> tuple[dict, int]:
    """Checkpoint contents ``state`` with the actor widened to ``actor``'s outputs: how a
    10-output policy takes on the clock action (``resume=RUN action.clock=c``).

    Every actor tensor the new outputs lengthen keeps its old rows; its new rows are zero
    (the output layer's weights and bias: a_c = tanh(0) = 0, the nominal phase rate, so the
    widened policy walks as before), except the fixed log σ, whose new entries are
    ``actor``'s own (``action.log_std``). Adam's moments of those tensors get zero rows.
    Returns ``(state, number of outputs added)``; ``state`` unchanged when nothing is added.
    A checkpoint with more outputs than ``actor`` raises ``ValueError``."""
    old_sd, new_sd = state["actor_state_dict"], actor.state_dict()
    lengthened = {k for k, v in new_sd.items()
                  if k in old_sd and v.ndim and old_sd[k].shape[1:] == v.shape[1:] and old_sd[k].shape != v.shape}
    if not lengthened:
        return state, 0
    added = {new_sd[k].shape[0] - old_sd[k].shape[0] for k in lengthened}
    if len(added) != 1 or min(added) < 0:
        raise ValueError("the checkpoint's policy has more outputs than this configuration's "
                         f"({', '.join(sorted(lengthened))}): outputs cannot be removed on resume")
    widened = dict(old_sd)
    for k in lengthened:
        old = old_sd[k]
        fill = new_sd[k].detach().clone() if "log_std" in k else torch.zeros_like(new_sd[k])
        fill[:old.shape[0]] = old
        widened[k] = fill
    out = dict(state, actor_state_dict=widened)
    if "optimizer_state_dict" in state:
        opt = {**state["optimizer_state_dict"]}
        params = [p for g in optimizer.param_groups for p in g["params"]]
        moments = {}
        for idx, s in opt["state"].items():
            s = dict(s)
            shape = params[int(idx)].shape
            for name in ("exp_avg", "exp_avg_sq"):
                if name in s and s[name].shape != shape:
                    grown = torch.zeros(shape, dtype=s[name].dtype)
                    grown[:s[name].shape[0]] = s[name]
                    s[name] = grown
            moments[idx] = s
        opt["state"] = moments
        out["optimizer_state_dict"] = opt
    return out, int(added.pop())
