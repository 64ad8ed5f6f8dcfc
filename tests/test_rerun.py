"""rerun recordings: rollout.rrd read back against the rollout table, and
train.rrd's scalars against metrics.csv, its 3D rollouts, resume; train.rrd's
blueprint."""

import csv
import os
import pathlib
import subprocess
import uuid

import numpy as np
import pytest
from cli import train

ROOT = pathlib.Path(__file__).resolve().parents[1]
REF = "default" if (ROOT / "conf" / "reference" / "default.yaml").is_file() else "standing"
TERMS = ("lfoot", "rfoot", "base_xvel", "base_zvel", "base_zpos", "base_orientation", "base_straight",
         "foot_orientation", "base_linear_accel", "base_angular_vel", "action_smooth")


def read_rrd(path):
    """{entity path: [pyarrow record batches]}."""
    from rerun.chunk import RrdReader

    out = {}
    for c in RrdReader(str(path)).stream().to_chunks():
        out.setdefault(c.entity_path, []).append(c.to_record_batch())
    return out


def read_blueprint(path):
    """The newest blueprint store of an .rrd (the one the viewer opens on), as
    {"views": [(class, name, origin)], "tabs": [names of the root's children], "active_tab": name,
    "timeline": str, "visible_series": {overridden entity: [bool]}}."""
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    stores = [list(reader.stream(store=b).to_chunks()) for b in reader.blueprints()]
    assert stores, f"{path} holds no blueprint"
    def sent(chunks):  # when a blueprint store was logged
        return max(max(rb.column("log_time").to_pylist()) for c in chunks
                   if "log_time" in (rb := c.to_record_batch()).schema.names)

    chunks = max(stores, key=sent)
    comp = {}
    for c in chunks:
        rb = c.to_record_batch()
        comp.setdefault(c.entity_path, {}).update({n: rb.column(n).to_pylist()[-1]
                                                   for n in rb.schema.names if ":" in n})
    one = lambda v: v[0] if v else None  # noqa: E731 - a mono component's value
    views = [tuple(one(v[f"ViewBlueprint:{k}"]) for k in ("class_identifier", "display_name", "space_origin"))
             for v in comp.values() if "ViewBlueprint:space_origin" in v]
    root = comp[f"/container/{uuid.UUID(bytes=bytes(one(comp['/viewport']['ViewportBlueprint:root_container'])))}"]
    label = {f"container/{e.rsplit('/', 1)[1]}": one(v.get("ContainerBlueprint:display_name"))
             for e, v in comp.items() if e.startswith("/container/")}
    visible = {e.split("/overrides/")[1].rsplit("/visualizers/", 1)[0]: v["SeriesLines:visible_series"]
               for e, v in comp.items() if "SeriesLines:visible_series" in v}
    return {"views": views, "tabs": [label.get(k) for k in root["ContainerBlueprint:contents"]],
            "active_tab": label.get(one(root.get("ContainerBlueprint:active_tab"))),
            "timeline": one(comp.get("/time_panel", {}).get("TimePanelBlueprint:timeline")), "visible_series": visible}


def column(batches, name):
    """A column's values over an entity's temporal (not static) chunks, in logging order."""
    temporal = [b for b in batches if {"sim_time", "iteration"} & set(b.schema.names) and name in b.schema.names]
    return [v for b in temporal for v in b.column(name).to_pylist()]


def _yaw_rot(q):
    w, x, y, z = q.T
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s, 0 * c], -1), np.stack([s, c, 0 * c], -1),
                     np.stack([0 * c, 0 * c, 1 + 0 * c], -1)], -2)


@pytest.fixture(scope="module")
def zero_eval(tmp_path_factory):
    from tsloco.eval import run_eval

    out = tmp_path_factory.mktemp("eval")
    return run_eval(policy="zero", speeds=[0.5], seconds=1.0, out_dir=str(out / "ev"),
                    overrides=[f"reference={REF}", "log.rerun_hz=40", "phase=0.2"])


def test_rollout_rrd_has_every_body_mesh_and_the_series(zero_eval):
    from tsloco.robot.model import build_model

    df, out = zero_eval
    ents = read_rrd(os.path.join(out, "rollout.rrd"))
    p = "/episodes/00_v0.50"
    m = build_model("floor")
    for b in range(1, m.nbody):
        path = f"{p}/world/robot/{m.body(b).name}"
        batches = ents[path]
        assert any("Transform3D:translation" in x.schema.names for x in batches), path
        meshes = [e for e in ents if e.startswith(path + "/")]
        assert meshes and all(any("Mesh3D:vertex_positions" in x.schema.names for x in ents[e]) for e in meshes)
    assert f"{p}/world/floor" in ents
    for series in ["base_vx/measured", "base_vx/command", "base_z/measured", "phi/left", "phi/right",
                   "reward/total", *[f"reward/r_{k}" for k in TERMS], "action/0_left_foot_x", "grf_z/left_measured"]:
        vals = column(ents[f"{p}/plots/{series}"], "Scalars:scalars")
        assert len(vals) == len(df), series
    np.testing.assert_allclose([v[0] for v in column(ents[f"{p}/plots/reward/total"], "Scalars:scalars")],
                               df["reward"], rtol=1e-12)
    # 3D frames at 40 Hz = the table's rows: the pelvis pose is the table's base
    tr = np.array(column(ents[f"{p}/world/robot/cassie-pelvis"], "Transform3D:translation"))
    np.testing.assert_allclose(tr.reshape(-1, 3), df[["base_x", "base_y", "base_z"]], atol=1e-6)
    q = np.array(column(ents[f"{p}/world/robot/cassie-pelvis"], "Transform3D:quaternion")).reshape(-1, 4)
    np.testing.assert_allclose(q[:, [3, 0, 1, 2]], df[["base_qw", "base_qx", "base_qy", "base_qz"]], atol=1e-6)
    # feet points (world) = base + R(yaw) · the table's heading-frame feet
    pts = np.array(column(ents[f"{p}/world/feet/measured"], "Points3D:positions")).reshape(-1, 2, 3)
    base = df[["base_x", "base_y", "base_z"]].to_numpy()
    R = _yaw_rot(df[["base_qw", "base_qx", "base_qy", "base_qz"]].to_numpy())
    for k, s in enumerate("lr"):
        feet_h = df[[f"foot_{s}_{c}" for c in "xyz"]].to_numpy()
        np.testing.assert_allclose(pts[:, k], base + np.einsum("nij,nj->ni", R, feet_h), atol=1e-5)
    st = [b for b in ents[f"{p}/world/feet/measured"] if "step" in b.schema.names]
    assert {"sim_time", "step"} <= set(st[0].schema.names)


def test_rerun_can_be_switched_off(tmp_path):
    from tsloco.eval import run_eval

    _, out = run_eval(policy="zero", speeds=[0.5], seconds=0.1, rerun=False, out_dir=str(tmp_path / "e"),
                      overrides=[f"reference={REF}"])
    assert os.path.isfile(os.path.join(out, "rollouts.parquet")) and not os.path.exists(os.path.join(out, "rollout.rrd"))


def test_train_rrd_scalars_rollouts_and_resume(tmp_path):
    from tsloco.viz.training import TrainingRecorder, metric_group

    run = tmp_path / "run"
    args = ["env.num_envs=2", "env.workers=1", "ppo.samples_per_iteration=40", "ppo.minibatch_size=20",
            "train.iterations=2", "reference=standing", "env.episode_steps=10", "log.rerun_rollout_every=2",
            "log.rerun_hz=40", f"hydra.run.dir={run}"]
    train(args, tmp_path)
    assert subprocess.run(["rerun", "rrd", "verify", str(run / "train.rrd")], capture_output=True,
                          timeout=120).returncode == 0
    with open(run / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    ents = read_rrd(run / "train.rrd")
    for name in rows[0]:
        if name in ("iteration", "samples"):
            continue
        batches = ents[f"/metrics/{metric_group(name)}"]
        names = [n for b in batches if "SeriesLines:names" in b.schema.names
                 for n in b.column("SeriesLines:names").to_pylist()[0]]
        values = np.array(column(batches, "Scalars:scalars"))[:, names.index(name)]
        np.testing.assert_allclose(values, [float(r[name]) for r in rows], rtol=1e-6, atol=1e-9)
        assert column(batches, "iteration") == [1, 2] and column(batches, "samples") == [40, 80]
    pelvis = [b for b in ents["/rollouts/it_000002/world/robot/cassie-pelvis"] if "step" in b.schema.names]
    assert {"sim_time", "step", "iteration"} <= set(pelvis[0].schema.names)
    assert set(pelvis[0].column("iteration").to_pylist()) == {2}
    assert not any(e.startswith("/rollouts/it_000001") for e in ents)
    _check_train_blueprint(run / "train.rrd", rollouts=[2])
    # resume: the previous file's content is kept, new iterations appended
    rec = TrainingRecorder(str(run))
    rec.log_metrics({**{k: float(v) for k, v in rows[-1].items()}, "iteration": 3, "samples": 120})
    rec.close()
    ents = read_rrd(run / "train.rrd")
    assert sorted(column(ents["/metrics/step_reward"], "iteration")) == [1, 2, 3]
    assert "/rollouts/it_000002/world/robot/cassie-pelvis" in ents and not os.path.exists(run / "train.rrd.prev")
    _check_train_blueprint(run / "train.rrd", rollouts=[2])  # a resumed run keeps the blueprint
    # resuming from the checkpoint of iteration 1 drops the later rollout, and its tab
    TrainingRecorder(str(run), resume_iteration=1).close()
    _check_train_blueprint(run / "train.rrd", rollouts=[])
    # an unreadable train.rrd (e.g. a killed run): its scalars are rebuilt from metrics.csv
    crashed = tmp_path / "crashed"
    crashed.mkdir()
    (crashed / "metrics.csv").write_text((run / "metrics.csv").read_text())
    (crashed / "train.rrd").write_bytes(b"not an rrd file")
    with pytest.warns(UserWarning, match="rebuilding its scalars from metrics.csv"):
        TrainingRecorder(str(crashed)).close()
    assert column(read_rrd(crashed / "train.rrd")["/metrics/return"], "iteration") == [1, 2]
    with pytest.raises(ValueError, match="rerun_rollout_every must be >= 0"):
        TrainingRecorder(str(tmp_path), rollout_every=-1)


def _check_train_blueprint(path, rollouts):
    """train.rrd opens on its learning curves (samples), the eleven terms, losses, throughput; a tab per rollout."""
    bp = read_blueprint(path)
    assert bp["timeline"] == "samples"
    assert bp["tabs"] == ["learning curves", "optimizer", *[f"it {it}" for it in rollouts]]
    assert bp["active_tab"] == "learning curves"
    origins = {o for cls, _, o in bp["views"] if cls == "TimeSeries"}
    assert {f"metrics/{g}" for g in ("return", "episode_length", "fall_rate", "speed_error", "step_reward", "loss",
                                     "throughput")} <= origins
    assert sorted(o for cls, _, o in bp["views"] if cls == "3D") == [f"rollouts/it_{it:06d}/world" for it in rollouts]
    batches = read_rrd(path)["/metrics/step_reward"]
    names = [b.column("SeriesLines:names").to_pylist()[0] for b in batches if "SeriesLines:names" in b.schema.names][0]
    shown = [n for n, v in zip(names, bp["visible_series"]["metrics/step_reward"]) if v]
    assert shown == [f"r_{t}" for t in TERMS]


def _blueprint_values(path, component: str) -> list:
    """Every value of a blueprint ``component`` (e.g. ``EyeControls3D:tracking_entity``) in an .rrd."""
    from rerun.chunk import RrdReader

    reader = RrdReader(str(path))
    out = []
    for b in reader.blueprints():
        for c in reader.stream(store=b).to_chunks():
            rb = c.to_record_batch()
            for n in rb.schema.names:
                if n.endswith(component):
                    out += [v for row in rb.column(n).to_pylist() if row for v in row]
    return out


def test_the_3d_eye_follows_the_pelvis_and_the_3d_layout_shows_the_scene_alone(zero_eval, tmp_path):
    from tsloco.eval import run_eval

    df, out = zero_eval
    rrd = os.path.join(out, "rollout.rrd")
    tracked = _blueprint_values(rrd, "EyeControls3D:tracking_entity")
    pelvis = "/episodes/00_v0.50/world/robot/cassie-pelvis"
    assert tracked and {"/" + t.lstrip("/") for t in tracked} == {pelvis}
    assert pelvis in read_rrd(rrd)  # an entity the recording has: the eye follows something real
    assert {v[0] for v in read_blueprint(rrd)["views"]} == {"3D", "TimeSeries"}
    _, out3d = run_eval(policy="zero", speeds=[0.5, 1.0], seconds=0.25, out_dir=str(tmp_path / "ev3d"),
                        overrides=[f"reference={REF}", "log.rerun_hz=40", "log.rerun_layout=3d"])
    bp = read_blueprint(os.path.join(out3d, "rollout.rrd"))
    assert [v[0] for v in bp["views"]] == ["3D", "3D"] and len(bp["tabs"]) == 2
    assert not _blueprint_values(os.path.join(out3d, "rollout.rrd"), "TimePanelBlueprint:play_state")  # plays
    _, end = run_eval(policy="zero", speeds=[0.5], seconds=0.25, out_dir=str(tmp_path / "evend"),
                      overrides=[f"reference={REF}", "log.rerun_hz=40", "log.rerun_open=end", "log.rerun_eye=behind"])
    import rerun.blueprint as rrb

    # the default eye sits to the robot's right (y < pelvis), "behind" behind it (x < pelvis)
    start = df[df.episode == 0].iloc[0]
    side_eye = _blueprint_values(rrd, "EyeControls3D:position")
    behind_eye = _blueprint_values(os.path.join(end, "rollout.rrd"), "EyeControls3D:position")
    assert side_eye[0][1] < start.base_y - 1.0 and side_eye[0][0] > start.base_x
    assert behind_eye[0][0] < start.base_x - 1.0 and abs(behind_eye[0][1] - start.base_y) < 1.0

    following = [rrb.components.PlayState.Following.value]  # the viewer on the last frame
    assert _blueprint_values(os.path.join(end, "rollout.rrd"), "TimePanelBlueprint:play_state") == following
