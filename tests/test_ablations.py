"""The ablation campaign: every ``conf/experiment`` arm differs from the walking recipe in
exactly the one thing it names, and ``analysis/ablations.py`` computes its table (first walk,
hold, ★, status, ratio, exact Mann–Whitney U) from synthetic runs with hand-computed answers."""

import os
import sys

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from analysis import ablations  # noqa: E402
from tsloco.config import compose, leaves, validate  # noqa: E402

ARMS = {  # arm: (what it changes from +experiment=walk, for both spaces unless the value says so)
    "ablate_orient_ref": {"gains.orient_target": ("neutral", "reference")},
    "ablate_logstd-2.0": {"action.log_std": ({"task": -2.5, "joint": -1.5}, -2.0)},
    "ablate_logstd-1.5": {"action.log_std": ({"task": -2.5, "joint": -1.5}, -1.5)},
    "ablate_vref_swing": {"gains.xd_ref_swing": (0.0, 1.0)},
    "ablate_init_ref": {"env.init_joint_vel": ("zero", "reference")},
    "ablate_task_ik": {"action.name": ({"task": "task", "joint": "joint"}, "task_ik"),
                       "action.log_std": ({"task": -2.5, "joint": -1.5}, -2.5),
                       "action.frame": ({"task": "pelvis", "joint": "heading"}, "pelvis")},
    "paper": {"ppo.learning_rate": (1e-3, 1e-4), "ppo.learning_rate_steps": ([[3.01e6, 3e-4]], []),
              "env.max_tilt_deg": (30, None)},
    "ablate_adam_paper": {"ppo.learning_rate": (1e-3, 1e-4), "ppo.learning_rate_steps": ([[3.01e6, 3e-4]], [])},
    "ablate_no_tilt": {"env.max_tilt_deg": (30, None)},
    "ablate_adam_per_sigma": {"ppo.learning_rate": (1e-3, 3.68e-4),
                              "ppo.learning_rate_steps": ([[3.01e6, 3e-4]], [[3.01e6, 1.10e-4]])},
}


@pytest.mark.parametrize("space", ["task", "joint"])
def test_walk_is_the_five_seeds_recipe_and_each_arm_changes_one_thing(space):
    walk = compose("train", [f"action={space}", "+experiment=walk"])
    validate(walk)
    assert walk.env.max_tilt_deg == 30 and walk.env.init_joint_vel == "zero" and walk.env.workers == 1
    assert walk.ppo.learning_rate == 1e-3 and list(walk.ppo.learning_rate_steps[0]) == [3.01e6, 3e-4]
    # the committed seed runs were trained with exactly this configuration
    saved = ablations.run_config(os.path.join(ROOT, "runs", f"{space}_fast_step_s4"))
    assert ablations.differs(walk, saved) == {}
    for arm, change in ARMS.items():
        cfg = compose("train", [f"+experiment={arm}"] + ([] if arm == "ablate_task_ik" else [f"action={space}"]))
        validate(cfg)
        expect = {k: (b[space] if isinstance(b, dict) else b, v) for k, (b, v) in change.items()}
        expect = {k: bv for k, bv in expect.items() if bv[0] != bv[1]}  # joint space's log σ is −1.5 already
        assert ablations.differs(cfg, walk) == expect, arm
        assert cfg.experiment_name == arm


def _run(root, name, space, seed, walks, lengths, arm=None, extra="", n=620):
    """A run directory: config, metrics (5000 samples per iteration) and a walking-bar table
    ``walks`` {iteration: walks}; ``lengths``: mean episode length per iteration (callable)."""
    d = os.path.join(root, name)
    os.makedirs(os.path.join(d, ".hydra"))
    with open(os.path.join(d, ".hydra", "config.yaml"), "w") as f:
        f.write(f"action:\n  name: {space}\nseed: {seed}\nenv:\n  episode_steps: 150\n{extra}"
                + (f"experiment_name: {arm}\n" if arm else ""))
    it = np.arange(1, n + 1)
    length = np.array([lengths(i) for i in it], float)
    good = length >= 150
    pd.DataFrame({"iteration": it, "samples": it * 5000, "wall_time_s": it * 10.0, "mean_reward": it * 0.1,
                  "mean_episode_length": length, "fall_rate": np.where(good, 0.0, 0.5),
                  "mean_speed_error": np.where(good, 0.1, 0.5)}).to_csv(os.path.join(d, "metrics.csv"), index=False)
    if walks is not None:
        pd.DataFrame({"checkpoint": [f"model_{i}.pt" for i in walks], "iteration": list(walks),
                      "samples": [i * 5000 for i in walks], "walks": list(walks.values())}
                     ).to_csv(os.path.join(d, "walking_bar.csv"), index=False)
    return d


def _walks(first, misses=(), stop=200, extra=None):
    w = {i: (first is not None and i >= first and i not in misses) for i in range(20, stop + 1, 20)}
    w.update(extra or {})
    return dict(sorted(w.items()))


def test_ablation_table_on_synthetic_runs(tmp_path, capsys):
    r = str(tmp_path)
    star = lambda i: 150.0 if 300 <= i < 400 else 100.0  # noqa: E731  ★ at it 300 (1.5 M samples)
    base = [_run(r, "b0", "task", 0, _walks(60), star),
            _run(r, "b1", "task", 1, _walks(80), lambda i: 100.0),
            # off the 20-grid, it 30 walks: not counted; it 120 misses: the hold starts at 140
            _run(r, "b2", "task", 2, _walks(100, misses=(120,), stop=240, extra={30: True}), lambda i: 100.0)]
    vref = "gains:\n  xd_ref_swing: 1.0\n"  # the baseline's configs lack the key: today's default is 0.0
    arm = [_run(r, "x0", "task", 0, _walks(40), lambda i: 100.0, "armx", vref),
           _run(r, "x1", "task", 1, _walks(20, misses=(60,)), lambda i: 100.0, "armx", vref)]
    slow = [_run(r, "y0", "task", 0, _walks(None, stop=80), lambda i: 50.0, "army", vref),  # behind at 3 M
            _run(r, "y1", "task", 1, None, lambda i: 120.0, "army", vref, n=660)]  # not evaluated; at the cap
    res = ablations.main([*arm, *slow, "--baseline", *base, "--cap", "3.2e6", "--no-planned",
                           "--out", str(tmp_path / "out")])
    runs = pd.read_csv(tmp_path / "out" / "runs.csv").set_index("run")
    assert runs.loc["b0", "first_samples"] == 300000 and runs.loc["b0", "hold_samples"] == 300000
    assert runs.loc["b0", "star_samples"] == 1.5e6 and pd.isna(runs.loc["b1", "star_samples"])
    assert runs.loc["b2", "first_samples"] == 500000 and runs.loc["b2", "bracket_samples"] == 400000
    assert runs.loc["b2", "hold_samples"] == 700000
    assert runs.loc["x1", "first_samples"] == 100000 and runs.loc["x1", "hold_samples"] == 400000
    assert list(runs["status"][["b0", "x0", "y0", "y1"]]) == ["holds", "holds", "behind at 3 M, trained to 3.10 M",
                                                               "cap"]
    assert runs.loc["b1", "status"] == "holds" and runs.loc["b1", "trained_samples"] == 3.1e6
    arms = pd.read_csv(tmp_path / "out" / "arms.csv").set_index("arm")
    assert arms.loc["armx", "differs"] == "`gains.xd_ref_swing` 0.0 → 1.0"
    assert arms.loc["walk", "first_mean"] == pytest.approx(400000)
    assert arms.loc["armx", "first_mean"] == pytest.approx(150000)
    assert arms.loc["armx", "first_ratio"] == pytest.approx(150000 / 400000)
    # exact two-sided Mann-Whitney, 2 against 3, both arm values below all three: U = 0, and
    # P(U = 0) = 1 / C(5, 2) = 0.1, so p = 0.2
    assert arms.loc["armx", "U"] == 0 and arms.loc["armx", "p"] == pytest.approx(0.2)
    assert not arms.loc["armx", "provisional"]
    # y0 never walks, but its last evaluated checkpoint (0.4 M) is before the baseline's 0.5 M:
    # its rank is unknown, so there is no test yet
    assert arms.loc["army", "provisional"] and pd.isna(arms.loc["army", "p"])
    md = (tmp_path / "out" / "ablations.md").read_text()
    assert "| armx | task | `gains.xd_ref_swing` 0.0 → 1.0 | 2 of 2 | 0.20 / 0.10 | 0.15 ± 0.07 | 0.38 | 0.200 |" in md
    assert os.path.getsize(tmp_path / "out" / "ablations.png") > 10000
    page = tmp_path / "page.md"
    page.write_text("# R\n<!-- ablations:begin -->\nold table\n<!-- ablations:end -->\nafter\n")
    ablations.update_page(str(page), md, str(tmp_path / "out" / "ablations.png"))
    assert page.read_text() == f"# R\n<!-- ablations:begin -->\n{md}<!-- ablations:end -->\nafter\n"
    assert (tmp_path / "img" / "ablations.png").stat().st_size > 10000
    assert "no walking-bar table" in capsys.readouterr().err  # y1: warned, not fatal
    assert res["arms"][0]["arm"] == "walk"


def test_ablation_runs_need_an_arm_name(tmp_path, capsys):
    b = _run(str(tmp_path), "b0", "task", 0, _walks(60), lambda i: 100.0)
    x = _run(str(tmp_path), "x0", "task", 0, _walks(60), lambda i: 100.0)
    with pytest.raises(SystemExit):
        ablations.main([x, "--baseline", b, "--out", str(tmp_path / "out")])
    assert "no experiment_name" in capsys.readouterr().err


def test_zero_residual_screen_of_an_arm_runs_its_recipe_and_is_cached(tmp_path):
    """The screen is the arm's own recipe with zero residuals: +experiment=walk ends episodes
    at a 30° tilt, so its episodes end by tilt or height, before the horizon."""
    s = ablations.screen("walk", "task", str(tmp_path), episodes=2)
    assert s["episodes"] == 2 and s["action"] == "task" and 0 < s["all"]["mean_steps"] < 150
    assert s["all"]["end_tilt"] + s["all"]["end_height"] == 2
    assert ablations.screen("walk", "task", str(tmp_path), episodes=0) == s  # cached
    assert ablations.screen("no_such_arm", "task", str(tmp_path), episodes=2) is None


def test_the_table_lists_every_planned_arm_with_what_it_changes():
    arms = pd.DataFrame([{"arm": "walk", "space": "task", "first_mean": 1.0, "length_3M": 100.0, "U": np.nan}])
    rows = ablations.planned_rows(arms).set_index(["arm", "space"])
    assert rows.loc[("ablate_orient_ref", "task"), "differs"] == "`gains.orient_target` neutral → reference"
    assert rows.loc[("ablate_orient_ref", "task"), "statuses"] == "not started"
    assert rows.loc[("ablate_task_ik", "task_ik"), "differs"].startswith("`action.name` task → task_ik")
    assert ("ablate_init_ref", "joint") in rows.index and ("paper", "joint") in rows.index
    assert ("ablate_vref_swing", "joint") not in rows.index  # a task-space arm (experiment_spaces)
    assert np.isnan(rows.loc[("paper", "task"), "length_3M"])


def test_an_arm_command_line_composes_with_cfg_job(tmp_path):
    """``python -m tsloco.train +experiment=<arm> ... --cfg job`` prints the arm's configuration
    (Hydra's flag and its value pass the override check) and starts nothing."""
    import subprocess

    r = subprocess.run([sys.executable, "-m", "tsloco.train", "+experiment=ablate_orient_ref", "action=task",
                        "seed=1", "--cfg", "job"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    cfg = OmegaConf.create(r.stdout)
    assert cfg.gains.orient_target == "reference" and cfg.experiment_name == "ablate_orient_ref" and cfg.seed == 1
    assert not os.path.exists(tmp_path / "outputs")
    run = os.path.join(ROOT, "runs", "ablate_vref_swing_task_s0")  # the run's own command line, resume= appended
    r = subprocess.run([sys.executable, "-m", "tsloco.train", f"resume={run}", "+experiment=ablate_vref_swing",
                        "action=task", "seed=0", "--cfg", "job"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert OmegaConf.create(r.stdout).gains.xd_ref_swing == 1.0
    bad = subprocess.run([sys.executable, "-m", "tsloco.train", "+experiment=ablate_nope", "--cfg", "job"],
                         cwd=tmp_path, capture_output=True, text=True)
    assert bad.returncode != 0 and "ablate_orient_ref" in bad.stderr  # the valid arms are listed


@pytest.mark.parametrize("log_std", [-2.5, -2.0, -1.5, -0.7])
def test_matched_recipe_scales_every_adam_step_by_sigma(log_std):
    """+experiment=matched: the walking recipe's steps (1e-3, then 3e-4 from 3.01 M samples)
    times sigma / sigma_joint, sigma read from action.log_std, to three significant figures."""
    cfg = compose("train", ["+experiment=matched", "action=task", f"action.log_std={log_std}"])
    validate(cfg)
    ratio = np.exp(log_std) / np.exp(-1.5)
    assert cfg.ppo.learning_rate == pytest.approx(1e-3 * ratio, rel=5e-3)
    assert float(f"{cfg.ppo.learning_rate:.3g}") == cfg.ppo.learning_rate
    (at, lr), = OmegaConf.to_container(cfg.ppo.learning_rate_steps, resolve=True)
    assert at == 3.01e6 and lr == pytest.approx(3e-4 * ratio, rel=5e-3)


@pytest.mark.parametrize("space, run", [("task", "ablate_adam_per_sigma_task_s0"), ("joint", "joint_fast_step_s0")])
def test_matched_recipe_is_arm_h_in_task_space_and_walk_in_joint_space(space, run):
    cfg = compose("train", ["+experiment=matched", f"action={space}"])
    assert ablations.differs(cfg, ablations.run_config(os.path.join(ROOT, "runs", run))) == {}
    assert cfg.experiment_name == "matched"


def test_step_sweep_drops_to_three_tenths_of_its_step():
    cfg = compose("train", ["+experiment=step", "action=joint", "ppo.learning_rate=3e-3"])
    validate(cfg)
    assert OmegaConf.to_container(cfg.ppo.learning_rate_steps, resolve=True) == [[3.01e6, 9e-4]]
    assert cfg.experiment_name == "step0.003"
    walk = compose("train", ["+experiment=walk", "action=joint"])
    assert ablations.differs(compose("train", ["+experiment=step", "action=joint"]), walk) == {}


@pytest.mark.parametrize("override, why", [("action.log_std=inf", "action.log_std must be a finite number"),
                                           ("action.log_std=abc", "action.log_std must be a finite number"),
                                           ("~action.log_std", "action.log_std is missing")])
def test_matched_recipe_refuses_a_bad_or_missing_log_std(override, why):
    from tsloco.config import ConfigError

    with pytest.raises(ConfigError, match=why):
        validate(compose("train", ["+experiment=matched", "action=task", override]))
