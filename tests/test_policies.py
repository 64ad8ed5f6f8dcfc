"""Shipped policies (``checkpoint=pretrained:<name>``): ship a real tiny run into a policy
library, then load it by name in eval, export and the analysis scripts; their outputs
go to outputs/pretrained/<name>/, never into the library."""

import os
import subprocess
import sys

import pytest
from cli import train

TINY = ["env.num_envs=2", "env.workers=1", "ppo.samples_per_iteration=40", "ppo.minibatch_size=20",
        "train.iterations=2", "reference=standing"]


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("policies")
    run = tmp / "run"
    train([*TINY, "action=task", "train.save_interval=1", f"hydra.run.dir={run}"], tmp)
    root = tmp / "lib"
    env = {**os.environ, "TSLOCO_POLICY_DIR": str(root)}
    r = subprocess.run([sys.executable, "-m", "tsloco.policies", "ship", str(run), "--name", "tiny"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    return root, run


def test_ship_copies_the_run_files_and_lists_the_policy(library):
    root, run = library
    for f in ("checkpoints/latest.pt", ".hydra/config.yaml", "manifest.json", "metrics.csv"):
        assert (root / "tiny" / f).read_bytes() == (run / f).read_bytes() or f == "manifest.json"
    env = {**os.environ, "TSLOCO_POLICY_DIR": str(root)}
    r = subprocess.run([sys.executable, "-m", "tsloco.policies", "list"], capture_output=True, text=True, env=env)
    assert "pretrained:tiny  iteration 2, 80 samples" in r.stdout


def test_ship_a_named_checkpoint_with_metrics_up_to_it(library, tmp_path):
    root, run = library[0].parent / "lib_early", library[1]
    env = {**os.environ, "TSLOCO_POLICY_DIR": str(root)}
    r = subprocess.run([sys.executable, "-m", "tsloco.policies", "ship", str(run / "checkpoints" / "model_1.pt"),
                        "--name", "early"], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (root / "early" / "checkpoints" / "latest.pt").read_bytes() == (run / "checkpoints" / "model_1.pt").read_bytes()
    assert (root / "early" / "metrics.csv").read_text().strip().splitlines()[1:] == \
        (run / "metrics.csv").read_text().strip().splitlines()[1:2]
    r = subprocess.run([sys.executable, "-m", "tsloco.policies", "list"], capture_output=True, text=True, env=env)
    assert "pretrained:early  iteration 1, 40 samples" in r.stdout
    r = subprocess.run([sys.executable, "-m", "tsloco.policies", "ship", str(run / "checkpoints" / "model_9.pt"),
                        "--name", "none"], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode != 0 and "Traceback" not in r.stderr and not (root / "none").exists()


def test_pretrained_name_in_eval_export_and_analysis(library, tmp_path, monkeypatch):
    root, _ = library
    monkeypatch.setenv("TSLOCO_POLICY_DIR", str(root))
    monkeypatch.chdir(tmp_path)
    before = sorted(p for p in root.rglob("*"))
    from tsloco.eval import run_eval
    from tsloco.export import export

    df, out = run_eval(checkpoint="pretrained:tiny", speeds=[0.5], seconds=0.1, rerun=False)
    assert out.startswith(str(tmp_path / "outputs" / "pretrained" / "tiny" / "eval"))
    assert len(df) == 4 and os.path.isfile(os.path.join(out, "rollouts.parquet"))
    doc = export("pretrained:tiny", onnx=False)
    assert doc["out_dir"] == str(tmp_path / "outputs" / "pretrained" / "tiny" / "export" / "it2")
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    from analysis.common import find_runs

    assert find_runs(["pretrained:tiny"]) == [str(root / "tiny")]
    assert sorted(p for p in root.rglob("*")) == before  # nothing written into the library


def test_unknown_pretrained_name_lists_the_available_ones(library, tmp_path):
    root, _ = library
    env = {**os.environ, "TSLOCO_POLICY_DIR": str(root)}
    r = subprocess.run([sys.executable, "-m", "tsloco.eval", "checkpoint=pretrained:walker", "speeds=[0.5]"],
                       cwd=tmp_path, capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode != 0
    assert "no shipped policy 'walker'" in r.stderr and "available: tiny" in r.stderr
    assert "Traceback" not in r.stderr
