"""All four figures of Duan et al., ICRA 2021 in one command, with a ``summary.md``.

1. learning curves (``learning_curves.py``) of the given training runs;
2. speed tracking and 3. GRF vs F_ref (``speed_tracking.py``, ``grf.py``) of one run per
   space — ``--task`` / ``--joint``, by default the run with the highest final mean
   episode return of that space — from one shared 2 kHz speed sweep;
4. exploration-noise coverage (``noise_coverage.py``; no policy involved).

Without run directories it uses the policies shipped with the package
(``pretrained:task``, ``pretrained:joint``); ``--quick`` instead first trains short runs itself (``python -m
tsloco.train`` as a multirun over both spaces and ``--seeds`` seeds into
``<out>/runs``) and uses small budgets everywhere: a smoke test of the whole
pipeline, not a reproduction (the paper's curves need ~10^4 iterations).

    python analysis/reproduce.py                                      # the shipped policies
    python analysis/reproduce.py outputs/multirun/<sweep>             # trained runs
    python analysis/reproduce.py --quick --out /tmp/repro             # trains tiny runs itself
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis import grf, learning_curves, noise_coverage, speed_tracking  # noqa: E402
from analysis.common import ROOT, SPACES, AnalysisError, cli, load_sweeps, out_dir  # noqa: E402

QUICK = {"iterations": 2, "seeds": 2, "num_envs": 4, "samples_per_iteration": 200, "noise_samples": 1000,
         "speeds": "0:2:1", "seconds": 3.0, "settle": 1.0}


def train_quick(out: str, a) -> str:
    """A multirun of both spaces × ``--seeds`` seeds with a tiny budget; returns the sweep directory."""
    sweep = os.path.join(out, "runs")
    cmd = [sys.executable, "-m", "tsloco.train", "-m", "action=task,joint", f"seed=range(0,{a.seeds})",
           f"train.iterations={a.iterations}", f"env.num_envs={a.num_envs}", "env.workers=1",
           f"ppo.samples_per_iteration={a.samples_per_iteration}",
           f"ppo.minibatch_size={max(1, a.samples_per_iteration // 2)}", f"reference={a.reference}",
           f"hydra.sweep.dir={sweep}", "log.tensorboard=false"]
    print("training:", " ".join(cmd[1:]), flush=True)
    r = subprocess.run(cmd, cwd=ROOT)
    if r.returncode != 0:
        raise AnalysisError(f"quick training failed (exit {r.returncode}): {' '.join(cmd[1:])}")
    return sweep


def best_run(runs: list[dict], space: str) -> str:
    """The run of ``space`` with the highest final mean episode return."""
    group = [r for r in runs if r["space"] == space]
    if not group:
        raise AnalysisError(f"no {space}-space run among the inputs; give --{space} RUN")
    return max(group, key=lambda r: float(r["metrics"]["mean_reward"].fillna(float("-inf")).iloc[-1]))["run"]


def _fmt(v, f=".2f") -> str:
    return "—" if v is None or v != v else format(v, f)


def summary_md(lc: dict, st: dict, gr: dict, nc: dict, a, out: str) -> str:
    rel = lambda p: os.path.relpath(p, out)  # noqa: E731
    L = ["# tsloco: the paper's four experiments\n", f"Written {time.strftime('%Y-%m-%d %H:%M')} by "
         f"`analysis/reproduce.py {' '.join(a.argv)}`.\n"]
    L += ["## 1. Sample efficiency (learning curves)\n", f"![learning curves]({rel(lc['figure'])})\n",
          f"Mean ± std over seeds of the mean episode return vs samples and wall-clock hours. "
          f"★: first iteration at which the seed-mean metrics meet the criterion ({lc['criteria']}).\n",
          "| space | runs | iterations | samples | final return | walks stably at (samples / hours) | runs walking |",
          "|---|---|---|---|---|---|---|"]
    for s, v in lc["spaces"].items():
        walk = f"{v['samples_to_walk']:,.0f} / {v['hours_to_walk']:.2f} h" if v["walks_stably"] else "not reached"
        L.append(f"| {s} | {v['runs']} | {v['iterations']} | {v['samples']:,.0f} | "
                 f"{v['final_reward_mean']:.2f} ± {v['final_reward_std']:.2f} | {walk} | "
                 f"{v['runs_walking']}/{v['runs']} |")
    L += ["\n## 2. Commanded velocity tracking\n", f"![speed tracking]({rel(st['figure'])})\n",
          f"Achieved = mean forward base velocity from {st['settle_s']:g} s to the episode's end "
          f"({st['seconds']:g} s episodes, one per commanded speed); hollow markers: the robot fell.\n",
          "| space | policy | mean abs. error (m/s) | speeds measured | speeds with a fall |", "|---|---|---|---|---|"]
    for s, v in st["spaces"].items():
        L.append(f"| {s} | {v['policy']} | {_fmt(v['mean_abs_error_mps'], '.3f')} | {v['speeds_measured']}/"
                 f"{v['speeds']} | {v['speeds_with_fall']} |")
    L += ["\n## 3. Ground reaction forces vs F_ref\n", f"![GRF]({rel(gr['figure'])})\n",
          "Reference stance periods (φ ≥ 0.5) on a normalized time grid, averaged over stances and both feet; "
          "Pearson r and RMS difference of measured GRF vs F_ref, mean over speeds "
          "(per speed and foot: `grf/grf_similarity.csv`).\n",
          "| space | vertical r | vertical RMS (N) | forward r | forward RMS (N) |", "|---|---|---|---|---|"]
    for s, v in gr["spaces"].items():
        L.append(f"| {s} | {_fmt(v['pearson_z'])} | {_fmt(v['rms_z_N'], '.0f')} | {_fmt(v['pearson_x'])} | "
                 f"{_fmt(v['rms_x_N'], '.0f')} |")
    L += ["\n## 4. Exploration noise in action space\n", f"![noise coverage]({rel(nc['figure'])})\n",
          f"{nc['samples_per_scenario']:,} samples per scenario (a sample: {nc['sample_definition']}). Area: "
          f"occupied {nc['cell_m'] * 100:g} cm cells in the forward–vertical plane, mean of the two feet; "
          f"upright: samples with pelvis tilt ≤ {nc['upright_tilt_deg']:g}°.\n",
          "| variant | scenario | mean episode length | area (cm²) | x / y / z 5–95 % (cm) | upright fraction | "
          "upright area (cm²) |", "|---|---|---|---|---|---|---|"]
    for p in nc["panels"]:
        L.append(f"| {p['variant']} | {p['scenario']} | {_fmt(p.get('mean_episode_length'), '.1f')} | "
                 f"{p['area_xz_cm2']:.0f} | {p['range_x_m'] * 100:.1f} / {p['range_y_m'] * 100:.1f} / "
                 f"{p['range_z_m'] * 100:.1f} | {p['upright_fraction']:.2f} | {p['upright_area_xz_cm2']:.0f} |")
    L += ["", "| ratio | scenario | area | x range | y range | z range |", "|---|---|---|---|---|---|"]
    for k, r in nc["ratios"].items():
        for sc, v in r.items():
            L.append(f"| {k} | {sc} | {_fmt(v['area_xz_cm2'])} | {_fmt(v['range_x_m'])} | {_fmt(v['range_y_m'])} "
                     f"| {_fmt(v['range_z_m'])} |")
    path = os.path.join(out, "summary.md")
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")
    return path


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="*", help="training run or sweep directories (none: the shipped policies "
                   "pretrained:task and pretrained:joint, or --quick)")
    p.add_argument("--quick", action="store_true", help="train tiny runs first and use small budgets")
    p.add_argument("--task", default=None, help="task-space run for speed tracking / GRF (default: best)")
    p.add_argument("--joint", default=None, help="joint-space run for speed tracking / GRF (default: best)")
    p.add_argument("--out", default=None, help="output directory (default outputs/figures/reproduce)")
    p.add_argument("--reference", default="default", help="reference library (quick training, noise study)")
    p.add_argument("--iterations", type=int, default=None, help=f"quick training iterations ({QUICK['iterations']})")
    p.add_argument("--seeds", type=int, default=None, help=f"quick training seeds per space ({QUICK['seeds']})")
    p.add_argument("--num-envs", type=int, default=None, help=f"quick training simulations ({QUICK['num_envs']})")
    p.add_argument("--samples-per-iteration", type=int, default=None,
                   help=f"quick training samples per iteration ({QUICK['samples_per_iteration']})")
    p.add_argument("--noise-samples", type=int, default=None, help="noise-coverage samples (50000; quick 1000)")
    p.add_argument("--speeds", default=None, help="speed sweep (0:2:0.25; quick 0:2:1)")
    p.add_argument("--seconds", type=float, default=None, help="seconds per sweep episode (8; quick 3)")
    p.add_argument("--settle", type=float, default=None, help="transient discarded (2 s; quick 1 s)")
    p.add_argument("--workers", type=int, default=None, help="threads for the noise study (default all cores)")
    a = p.parse_args(argv)
    a.argv = list(sys.argv[1:] if argv is None else argv)
    full = {"iterations": None, "seeds": None, "num_envs": None, "samples_per_iteration": None,
            "noise_samples": 50000, "speeds": "0:2:0.25", "seconds": 8.0, "settle": 2.0}
    for k, v in (QUICK if a.quick else full).items():
        if getattr(a, k) is None:
            setattr(a, k, v)
    if not a.runs and not a.quick:
        from tsloco.runs import PREFIX, available_policies as available

        shipped = [f"{PREFIX}{n}" for n in SPACES if n in available()]
        if len(shipped) < len(SPACES):
            p.error("no shipped policies pretrained:task and pretrained:joint here: give training run "
                    "directories, or --quick to train tiny runs first")
        a.runs = shipped
    for k in ("iterations", "seeds", "num_envs", "samples_per_iteration", "noise_samples"):
        if getattr(a, k) is not None and getattr(a, k) < 1:
            p.error(f"--{k.replace('_', '-')} must be >= 1")
    return a


def run(a) -> dict:
    out = out_dir(a.out, "reproduce")
    runs = list(a.runs) or [train_quick(out, a)]
    lc_args = learning_curves.parse_args([*runs, "--out", os.path.join(out, "learning_curves")])
    lc = learning_curves.run(lc_args)
    loaded = learning_curves.load_runs(runs)
    chosen = {s: getattr(a, s) or best_run(loaded, s) for s in SPACES}
    sweep = ["--task", chosen["task"], "--joint", chosen["joint"], "--speeds", a.speeds, "--seconds",
             str(a.seconds), "--settle", str(a.settle)]
    st_args = speed_tracking.parse_args([*sweep, "--out", os.path.join(out, "speed_tracking")])
    gr_args = grf.parse_args([*sweep, "--out", os.path.join(out, "grf")])
    sweeps = load_sweeps(st_args, out)
    st = speed_tracking.run(st_args, sweeps)
    gr = grf.run(gr_args, sweeps)
    nc_argv = ["--samples", str(a.noise_samples), "--reference", a.reference, "--out",
               os.path.join(out, "noise_coverage")] + ([] if a.workers is None else ["--workers", str(a.workers)])
    nc = noise_coverage.run(noise_coverage.parse_args(nc_argv))
    md = summary_md(lc, st, gr, nc, a, out)
    return {"summary": md, "out": out, "runs": runs, "chosen": chosen, "learning_curves": lc,
            "speed_tracking": st, "grf": gr, "noise_coverage": nc}


def report(res: dict) -> None:
    print(f"summary: {res['summary']}")


def main(argv=None) -> dict:
    return cli(parse_args, run, report, argv)


if __name__ == "__main__":
    main()
