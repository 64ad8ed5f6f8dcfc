"""Policy export: TorchScript and ONNX reproduce the in-process actions of the
training code's inference policy; the JSON sidecar describes the interface."""

import json
import os

import numpy as np
import pytest
import torch


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A 1-iteration training run written by TslocoRunner itself (in-process, no Hydra app)."""
    from omegaconf import OmegaConf

    from tsloco.config import compose, make_env, ppo_config, reference_table
    from tsloco.training.run_files import write_manifest
    from tsloco.training.runner import TslocoRunner

    run = tmp_path_factory.mktemp("run")
    cfg = compose("train", ["env.num_envs=2", "env.workers=1", "ppo.samples_per_iteration=40", "ppo.minibatch_size=20",
                            "reference=standing", "action.scale=0.5", "ppo.obs_normalization=true"])
    os.makedirs(run / ".hydra")
    OmegaConf.save(cfg, run / ".hydra" / "config.yaml")
    torch.manual_seed(0)
    env = make_env(cfg)
    runner = TslocoRunner(env, ppo_config(cfg, env.num_envs), str(run))
    runner.learn(1)
    write_manifest(str(run), reference_table(cfg).hash)
    return run


@pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")
def test_exported_policy_reproduces_in_process_actions(run_dir, tmp_path):
    import onnx
    from onnx.reference import ReferenceEvaluator
    from omegaconf import OmegaConf
    from tensordict import TensorDict

    from tsloco.eval import rollout
    from tsloco.export import main
    from tsloco.training.runner import TslocoRunner
    from tsloco.config import make_env, ppo_config

    out = tmp_path / "export"
    main([f"checkpoint={run_dir}", f"out={out}"])
    assert {"policy.pt", "policy.onnx", "policy.json"} <= set(os.listdir(out))
    # in-process: the training code's own inference policy on real observations
    cfg = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    env = make_env(cfg)
    runner = TslocoRunner(env, ppo_config(cfg, env.num_envs), str(tmp_path / "scratch"))
    runner.load(str(run_dir / "checkpoints" / "latest.pt"))
    policy = runner.get_inference_policy()
    seen = []

    def policy_actions(obs):
        seen.append(obs)
        with torch.inference_mode():
            return policy(TensorDict({"policy": torch.as_tensor(obs, dtype=torch.float32)}, batch_size=[2])).numpy()

    rollout(env, policy_actions, 10, progress=False)
    obs = np.concatenate(seen).astype(np.float32)
    with torch.inference_mode():
        expected = policy(TensorDict({"policy": torch.as_tensor(obs)}, batch_size=[len(obs)])).numpy()
    assert np.abs(expected).max() > 1e-3  # a real, non-trivial policy output
    scripted = torch.jit.load(str(out / "policy.pt"))
    np.testing.assert_allclose(scripted(torch.as_tensor(obs)).detach().numpy(), expected, atol=1e-6)
    model = onnx.load(str(out / "policy.onnx"))
    onnx.checker.check_model(model)
    assert [i.name for i in model.graph.input] == ["obs"] and [o.name for o in model.graph.output] == ["actions"]
    got = ReferenceEvaluator(model).run(None, {"obs": obs})[0]
    np.testing.assert_allclose(got, expected, atol=1e-5)


def test_sidecar_describes_the_interface(run_dir, tmp_path):
    from tsloco.export import export

    doc = json.load(open(os.path.join(export(str(run_dir), str(tmp_path / "e"), onnx=False)["out_dir"],
                                      "policy.json")))
    layout = doc["input"]["layout"]
    assert [x["start"] for x in layout] == list(np.cumsum([0] + [x["size"] for x in layout])[:-1])
    assert sum(x["size"] for x in layout) == 47 and layout[-1]["name"] == "phase_sin_cos"
    assert doc["output"]["order"][:3] == ["left_foot_x", "left_foot_y", "left_foot_z"]
    assert doc["output"]["scale"] == [0.5] * 10 and doc["output"]["units"][6] == "rad"
    assert doc["control"]["policy_hz"] == pytest.approx(40.0) and doc["control"]["ticks_per_action"] == 50
    manifest = json.load(open(run_dir / "manifest.json"))
    assert doc["reference"]["library_hash"] == manifest["reference_library_hash"] != "unknown"
    assert doc["gains"]["kp_swing"] == [300.0, 150.0, 400.0] and doc["checkpoint"]["iteration"] == 1
    assert doc["input"]["normalization"] == "inside the network" and doc["files"]["onnx"] is None


def test_export_errors_are_clear(tmp_path, capsys):
    from tsloco.export import main

    with pytest.raises(SystemExit, match="does not exist"):
        main([f"checkpoint={tmp_path / 'missing'}"])
    (tmp_path / "x.pt").write_text("text")
    with pytest.raises(SystemExit, match="is not a checkpoint"):
        main([f"checkpoint={tmp_path / 'x.pt'}"])
    with pytest.raises(SystemExit):
        main(["ckpt=1"])
    assert "unknown argument 'ckpt=1'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0 and "checkpoint=" in capsys.readouterr().out
