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
