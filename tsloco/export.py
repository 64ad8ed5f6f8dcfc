"""``python -m tsloco.export checkpoint=<run dir or .pt> [out=<dir>]``: a trained policy for deployment.

docs/evaluation.md, "Export". Writes, by default into
``<run>/export/it<iteration>/``:

* ``policy.pt`` — TorchScript of the actor (rsl-rl's ``as_jit``: observation
  normalization, MLP, tanh), ``actions = module(obs)`` with ``obs`` (B, 47) float32;
* ``policy.onnx`` — the same network in ONNX (opset 18, input ``obs`` (batch, 47),
  output ``actions`` (batch, 10)), exported with ``torch.onnx.export(dynamo=True)``;
* ``policy.json`` — what a deployment needs besides the network: observation layout
  and order (units, frames), action order, scales and units, the residual rule, the
  control rates (40 Hz policy, 2 kHz controller, residual held for 50 ticks), the
  controller gains, the phase clock, the actuator model, and the reference library
  (its configuration and content hash: the policy only works with that library).

Outputs are deterministic: a = tanh(MLP(normalize(obs))) ∈ [−1, 1]^10 (paper, "RL
problem"); the training noise (fixed log σ) is recorded, not applied.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import logging
import os
import sys
import warnings

import torch
from omegaconf import OmegaConf

from tsloco.env.cassie_env import OBS_DIM, OBS_LAYOUT, TICK_DT, TICKS
from tsloco.runs import CheckpointError, Run, open_run

OBS_DOC = {
    "cmd_vx": ("m/s", "commanded forward speed"),
    "base_linvel": ("m/s", "pelvis linear velocity x y z, world frame"),
    "base_angvel": ("rad/s", "pelvis angular velocity x y z, pelvis frame (IMU)"),
    "base_quat": ("", "pelvis orientation quaternion w x y z (world)"),
    "motor_pos": ("rad", "motor joint positions, motor order"),
    "motor_vel": ("rad/s", "motor joint velocities, motor order"),
    "passive_pos": ("rad", "left shin, left tarsus, right shin, right tarsus (encoders)"),
    "passive_vel": ("rad/s", "left shin, left tarsus, right shin, right tarsus"),
    "feet_pos": ("m", "sole midpoints relative to the pelvis, heading frame (pelvis yaw only): L x y z, R x y z"),
    "phase_sin_cos": ("", "sin(2π·phase), cos(2π·phase); phase ∈ [0, 1), 0 = left-foot lift-off"),
}
MOTORS = tuple(f"{s}-{j}" for s in ("left", "right") for j in ("hip-roll", "hip-yaw", "hip-pitch", "knee", "foot"))


class ExportError(ValueError):
    """Bad export arguments."""


def _sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def observation_layout() -> list[dict]:
    out, start = [], 0
    for name, size in OBS_LAYOUT:
        unit, doc = OBS_DOC[name]
        out.append({"name": name, "start": start, "size": size, "unit": unit, "description": doc})
        start += size
    assert start == OBS_DIM
    return out


def _residual_text(action: str, frame: str, orient_target: str) -> str:
    """How the residual becomes controller targets, for the sidecar (one sentence per action space)."""
    theta_ref = "q_ref(phase, v_cmd)[hip yaw, foot]" if orient_target == "reference" else "orient_neutral"
    return {"task": f"feet: x_target = x_ref(phase, v_cmd) + residual[0:6] ({frame} frame, relative to the pelvis); "
                    f"hip yaw / foot pitch: theta_target = {theta_ref} + residual[6:10]",
            "joint": "q_target = q_ref(phase, v_cmd) + residual (motor order)",
            "task_ik": f"q_target = q_ref(phase, v_cmd) + J(q)^+ residual[0:6] on hip roll, hip pitch, knee "
                       f"(differential IK, {frame} frame) and q_ref + residual[6:10] on hip yaw, foot, into the "
                       "joint PD"}[action]


def sidecar(run: Run, files: dict) -> dict:
    """The ``policy.json`` content for an opened checkpoint (:func:`tsloco.runs.open_run`)."""
    import numpy as np

    from tsloco.config import env_config, reference_table
    from tsloco.eval.rollout import action_names
    from tsloco.sim.batch import FOOT_ACTIONS
    from tsloco.provenance import git_sha

    cfg = run.config
    env_cfg = env_config(cfg)
    action = str(cfg.action.name)
    reference = reference_table(cfg)
    plain = lambda node: OmegaConf.to_container(node, resolve=True)  # noqa: E731
    units = ["m"] * 6 + ["rad"] * 4 if action in FOOT_ACTIONS else ["rad"] * 10
    clock = env_cfg.clock
    if clock is not None:
        units.append("1")  # the clock action: a relative phase rate
    return {
        "format": "tsloco-policy/1",
        "paper": "Duan et al., Learning Task Space Actions for Bipedal Locomotion, ICRA 2021",
        "files": files,
        "checkpoint": {"path": os.path.abspath(run.checkpoint), "sha256": _sha256(run.checkpoint),
                       "iteration": run.iteration, "run_dir": os.path.abspath(run.run_dir)},
        "input": {"name": "obs", "shape": [None, OBS_DIM], "dtype": "float32", "layout": observation_layout(),
                  "motor_order": list(MOTORS),
                  "normalization": "inside the network" if cfg.ppo.obs_normalization else "none"},
        "output": {"name": "actions", "shape": [None, env_cfg.num_actions], "dtype": "float32",
                   "range": [-1.0, 1.0], "order": list(action_names(action, clock is not None)), "units": units,
                   "scale": [float(v) for v in np.asarray(env_cfg.action_scale)],
                   "residual": "residual = scale * action[0:10]; " + _residual_text(
                       action, env_cfg.task_frame, cfg.gains.get("orient_target", "neutral")),
                   "deterministic": "tanh of the actor's mean; training noise log_std below is not applied",
                   "log_std": float(cfg.action.log_std)},
        "action_space": action,
        "control": {"policy_hz": 1.0 / (TICKS * TICK_DT), "controller_hz": 1.0 / TICK_DT, "ticks_per_action": TICKS,
                    "hold": "the residual is held for the policy step's ticks; x_ref, F_ref, phi and the "
                            "phase are updated every tick",
                    "phase": "advanced every tick by dt / period(v_cmd) (reference library)" if clock is None else
                             f"advanced every tick by dt * (1 + {clock} * action[10]) / period(v_cmd) (reference "
                             "library; action[10], the clock action, held for the policy step)"},
        "gains": plain(cfg.gains),
        "actuator": plain(cfg.sim.actuator) if "actuator" in cfg.sim else None,
        "reference": {"config": plain(cfg.reference), "library_hash": reference.hash,
                      "trained_library_hash": run.trained_reference_hash},
        "env": {"episode_steps": int(cfg.env.episode_steps), "speed_range": list(cfg.env.speed_range),
                "fall_height": float(cfg.env.fall_height)},
        "versions": {"torch": torch.__version__, **git_sha()},
    }


def export(checkpoint: str, out_dir: str | None = None, onnx: bool = True) -> dict:
    """Export ``checkpoint``; returns the sidecar dict (also written as policy.json)."""
    from tsloco.runs import output_dir

    run = open_run(checkpoint)
    actor = run.actor()
    out_dir = out_dir or os.path.join(output_dir(run.run_dir), "export", f"it{run.iteration}")
    os.makedirs(out_dir, exist_ok=True)
    files = {"torchscript": "policy.pt", "onnx": "policy.onnx" if onnx else None, "sidecar": "policy.json"}
    with warnings.catch_warnings():  # torch 2.13 deprecates TorchScript; it still is the C++/libtorch format
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.jit.script(actor.as_jit().to("cpu")).save(os.path.join(out_dir, files["torchscript"]))
    if onnx:
        model = actor.as_onnx().to("cpu").eval()  # rsl-rl-lib 5.5.2: no arguments
        quiet = logging.getLogger("torch.onnx")  # "torchvision is not installed" notices
        level = quiet.level
        quiet.setLevel(logging.ERROR)
        try:
            with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                torch.onnx.export(model, model.get_dummy_inputs(), os.path.join(out_dir, files["onnx"]),
                                  input_names=model.input_names, output_names=model.output_names, opset_version=18,
                                  dynamo=True, external_data=False, verbose=False,
                                  dynamic_shapes={"x": {0: torch.export.Dim("batch")}})
        finally:
            quiet.setLevel(level)
    doc = sidecar(run, files)
    with open(os.path.join(out_dir, files["sidecar"]), "w") as f:
        json.dump(doc, f, indent=2)
    doc["out_dir"] = out_dir
    return doc


def main(argv: list[str] | None = None) -> None:
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m tsloco.export",
        description="A trained policy for deployment: TorchScript (policy.pt), ONNX (policy.onnx) and "
                    "policy.json (observation layout, action order and units, rates, gains, actuator, "
                    "reference library hash), by default in <run>/export/it<iteration>/.",
        epilog="example: python -m tsloco.export checkpoint=pretrained:task out=/tmp/task_policy")
    ap.add_argument("options", nargs="*", metavar="KEY=VALUE",
                    help="checkpoint=<run dir, .pt or pretrained:NAME> (required), out=<dir>, onnx=true|false")
    args = {}
    for a in ap.parse_args(sys.argv[1:] if argv is None else argv).options:
        if "=" not in a or a.split("=", 1)[0] not in ("checkpoint", "out", "onnx"):
            ap.error(f"unknown argument {a!r}; give checkpoint=<run dir or .pt> [out=<dir>] [onnx=false]")
        k, v = a.split("=", 1)
        args[k] = v
    if not args.get("checkpoint"):
        ap.error("give checkpoint=<run dir or .pt>")
    try:
        doc = export(args["checkpoint"], args.get("out"), args.get("onnx", "true").lower() not in ("false", "0", "no"))
    except CheckpointError as exc:
        raise SystemExit(f"error: {exc}") from None
    print(f"exported iteration {doc['checkpoint']['iteration']} -> {doc['out_dir']}: "
          + ", ".join(v for v in doc["files"].values() if v))


if __name__ == "__main__":
    main()
