"""The command line of :mod:`tsloco.eval` (Hydra, ``conf/eval.yaml``).

Options are composed and checked before Hydra creates the eval directory, so a
bad value, a missing checkpoint or a file that is not a checkpoint exits with a
one-line message and nothing written.
"""

from __future__ import annotations

import re
import sys

import hydra
from omegaconf import DictConfig

from tsloco.config import compose, compose_error, overrides_only
from tsloco.eval.api import EvalError, check, default_out_dir, evaluate


def _cli_error(msg: str) -> None:
    raise SystemExit(f"error: {msg}")


def rewrite_argv(argv: list[str]) -> list[str]:
    """Compose and check the options first (clear errors, no directories); then choose
    the eval directory unless ``hydra.run.dir`` is given."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from tsloco.runs import CheckpointError

    if any(a in ("-h", "--help", "--hydra-help") for a in argv):
        return list(argv)  # Hydra prints the help; nothing is checked or written
    if any(a in ("-m", "--multirun") for a in argv):
        _cli_error("tsloco.eval runs one evaluation; give several speeds=[...] instead of a multirun")
    overrides = [a for a in overrides_only(argv) if not a.startswith("hydra")]
    try:
        cfg = compose("eval", overrides)
        run = check(cfg)
        out = list(argv)
        if not any(a.startswith("hydra.run.dir=") for a in argv):
            path = default_out_dir(cfg, run)
            # first: Hydra's parser takes the overrides before any flag (``--cfg job``)
            out.insert(0, f"hydra.run.dir={path}" if re.fullmatch(r"[\w/.\-]+", path) else f"hydra.run.dir='{path}'")
        return out
    except (HydraException, OmegaConfBaseException) as exc:
        _cli_error(compose_error(exc))
    except (CheckpointError, EvalError) as exc:
        _cli_error(str(exc))


@hydra.main(config_path="../conf", config_name="eval", version_base=None)
def _eval(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    from tsloco.runs import CheckpointError

    out_dir = HydraConfig.get().runtime.output_dir
    try:
        df, out_dir = evaluate(cfg, out_dir)
    except (CheckpointError, EvalError) as exc:
        _cli_error(str(exc))
    n_ep = df["episode"].nunique() if len(df) else 0
    if len(df):
        from tsloco.eval.walking import format_report, walking_report

        print(format_report(walking_report(df)))
    print(f"{len(df)} rows, {n_ep} episodes -> {out_dir}")


def main() -> None:
    argv = rewrite_argv(sys.argv[1:])
    sys.argv = [sys.argv[0]] + argv
    _eval()


if __name__ == "__main__":
    main()
