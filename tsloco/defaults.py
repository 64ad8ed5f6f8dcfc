"""The paper's numbers as ``conf/`` holds them: the one source of truth, read once.

The typed configuration parts take their defaults from the same YAML files Hydra
composes, so ``Gains()`` is ``conf/gains/paper.yaml``, ``RewardConfig()`` is
``conf/reward/paper.yaml`` and ``EnvConfig()`` the ``env`` node of ``conf/train.yaml``
(README, "Architecture": the paper section → module table; docs/development.md, "Module map"). Each file is parsed once
per process; every call returns a fresh copy.
"""

from __future__ import annotations

import copy
import functools
import os

# conf/ at the project root; inside the package it is tsloco/conf (a link in the source
# tree, the files themselves in an installed wheel)
CONF_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "conf")


@functools.cache
def _read(path: str) -> dict:
    from omegaconf import OmegaConf

    node = OmegaConf.load(os.path.join(CONF_DIR, path))
    return OmegaConf.to_container(node, resolve=False)


def conf_values(path: str, node: str | None = None) -> dict:
    """The values of ``conf/<path>`` (or of its top-level ``node``), a fresh copy.

    ``path`` is relative to ``conf/``, e.g. ``"gains/paper.yaml"``; Hydra's own keys
    (``defaults``, ``hydra``) are left out."""
    values = _read(path)
    values = values[node] if node is not None else {k: v for k, v in values.items()
                                                     if k not in ("defaults", "hydra")}
    return copy.deepcopy(values)
