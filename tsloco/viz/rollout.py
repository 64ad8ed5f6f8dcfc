"""One evaluation episode in the rerun viewer (docs/evaluation.md, "rerun recordings").

Under an entity prefix ``P`` (``episodes/<k>_v<speed>`` in ``rollout.rrd``,
``rollouts/it_<iteration>`` in ``train.rrd``):

* ``P/world/robot/<body>``: each body's world pose per logged frame, its Menagerie
  meshes as static children (:mod:`tsloco.viz.robot`); ``P/world/floor`` (z = 0,
  floor variants only);
* ``P/world/feet/{measured,target,reference}``: the sole sites, x_ref + residual
  (task actions only) and x_ref, as points per frame, plus the measured and
  reference paths of the whole episode as line strips (``…_path``);
* ``P/world/forces/{grf,f_ref}``: measured GRF (world frame, that tick's) and F_ref
  (heading frame rotated to world) as arrows at the measured feet, 1 m per
  ``FORCE_SCALE`` N; ``…/forces/push``: a push on the pelvis (:mod:`tsloco.eval.perturb`),
  an arrow ending at the pelvis, 1 m per ``PUSH_SCALE`` N (pushes are 100-300 N);
* ``P/plots/…``: base forward velocity vs command, base height vs reference, φ per
  leg, vertical GRF vs F_ref, the reward and every ``r_<term>``, the actions.

Time lines: ``sim_time`` (seconds since the episode start) and ``step`` (policy
step); ``extra_times`` (e.g. ``iteration``) adds constant time columns. 3D frames are
logged at ``hz`` (default 200 Hz, every 10th 2 kHz tick; 2000 = every tick), plots at
the policy rate. Bulk data go through ``send_columns`` (one chunk per entity).
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from tsloco.references.table import BASE_Z, F_REF, PHI, X_REF
from tsloco.sim.batch import FOOT_ACTIONS
from tsloco.viz.robot import Kinematics, body_names, heading_to_world, rotate_heading, visual_geoms

FORCE_SCALE = 1000.0  # N per metre of a GRF or F_ref arrow
PUSH_SCALE = 250.0  # N per metre of the push arrow
FEET_COLORS = {"measured": (30, 30, 30), "target": (240, 160, 0), "reference": (0, 170, 80)}


def open_recording(path: str, application_id: str = "tsloco", recording_id: str | None = None,
                   blueprint=None) -> rr.RecordingStream:
    """A non-global recording streaming into ``path`` (an .rrd file; no viewer)."""
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    rec.save(path, default_blueprint=blueprint)
    return rec


def _quat_xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(q_wxyz[..., [1, 2, 3, 0]])


def log_robot_static(rec: rr.RecordingStream, m, prefix: str) -> None:
    """The robot's meshes under ``prefix/<body>`` (static)."""
    for g in visual_geoms(m):
        path = f"{prefix}/{g.body}/{g.name}"
        rec.log(path, rr.Transform3D(translation=g.pos, quaternion=_quat_xyzw(g.quat)), static=True)
        rec.log(path, rr.Mesh3D(vertex_positions=g.vertices, triangle_indices=g.faces, vertex_normals=g.normals,
                                albedo_factor=g.color), static=True)


def _floor(rec, path: str, x_range, y_range) -> None:
    (x0, x1), (y0, y1) = x_range, y_range
    v = np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], np.float32)
    rec.log(path, rr.Mesh3D(vertex_positions=v, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                            vertex_normals=[[0, 0, 1]] * 4, albedo_factor=(200, 200, 190, 255)), static=True)


def _series(rec, path, times, values, color=None, name=None) -> None:
    if color is not None or name is not None:
        rec.log(path, rr.SeriesLines(colors=None if color is None else [color],
                                     names=None if name is None else [name]), static=True)
    rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=np.asarray(values, float)))


def _times(sim_time, step, extra_times) -> list:
    n = len(step)
    cols = [rr.TimeColumn("sim_time", duration=np.asarray(sim_time, float)),
            rr.TimeColumn("step", sequence=np.asarray(step, np.int64))]
    for name, value in (extra_times or {}).items():
        cols.append(rr.TimeColumn(name, sequence=np.full(n, int(value), np.int64)))
    return cols


def log_episode(rec: rr.RecordingStream, m, ep, prefix: str, hz: float = 200.0, action_names=None,
                extra_times: dict | None = None, kinematics: Kinematics | None = None, floor: bool = True) -> int:
    """Log one :class:`tsloco.eval.Episode` under ``prefix``; returns the number of 3D frames.

    ``m``: the MjModel the episode ran on (for meshes and kinematics); ``floor``: draw
    the floor (false for the hung robot).
    """
    S, T = ep.qpos.shape[:2]
    dt = ep.dt
    stride = max(1, int(round(1.0 / (hz * dt)))) if hz and hz > 0 else T
    kin = kinematics or Kinematics(m)
    flat = lambda a: a.reshape(S * T, *a.shape[2:])  # noqa: E731
    ticks = np.arange(0, S * T, stride)
    qpos, ref, grf = flat(ep.qpos)[ticks], flat(ep.ref)[ticks], flat(ep.grf)[ticks]
    xpos, xquat, soles = kin(qpos)
    K = len(ticks)
    times = _times(ticks * dt, ticks // T, extra_times)
    world = f"{prefix}/world"
    rec.log(world, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if floor:
        _floor(rec, f"{world}/floor", (float(qpos[:, 0].min()) - 2.0, float(qpos[:, 0].max()) + 2.0),
               (float(qpos[:, 1].min()) - 1.5, float(qpos[:, 1].max()) + 1.5))
    log_robot_static(rec, m, f"{world}/robot")
    for b, name in enumerate(body_names(m)):
        if b == 0:
            continue
        rec.send_columns(f"{world}/robot/{name}", indexes=times,
                         columns=rr.Transform3D.columns(translation=xpos[:, b], quaternion=_quat_xyzw(xquat[:, b])))

    base_p, base_q = qpos[:, 0:3], qpos[:, 3:7]
    feet = {"measured": soles, "reference": heading_to_world(base_p, base_q, ref[:, X_REF].reshape(K, 2, 3))}
    if ep.action in FOOT_ACTIONS:
        feet["target"] = heading_to_world(base_p, base_q, flat(ep.x_target)[ticks].reshape(K, 2, 3))
    for kind, pts in feet.items():
        path = f"{world}/feet/{kind}"
        rec.log(path, rr.Points3D.from_fields(colors=[FEET_COLORS[kind]], radii=[0.015]), static=True)
        rec.send_columns(path, indexes=times, columns=rr.Points3D.columns(positions=pts.reshape(-1, 3)).partition([2] * K))
        if kind != "target":
            rec.log(f"{path}_path", rr.LineStrips3D([pts[:, 0], pts[:, 1]], colors=[FEET_COLORS[kind]],
                                                    radii=[0.003]), static=True)
    f_ref = rotate_heading(base_q, ref[:, F_REF].reshape(K, 2, 3))
    for kind, vec, color in (("grf", grf.reshape(K, 2, 3), (220, 40, 40)), ("f_ref", f_ref, (40, 90, 220))):
        path = f"{world}/forces/{kind}"
        rec.log(path, rr.Arrows3D.from_fields(colors=[color], radii=[0.006]), static=True)
        rec.send_columns(path, indexes=times, columns=rr.Arrows3D.columns(
            origins=soles.reshape(-1, 3), vectors=vec.reshape(-1, 3) / FORCE_SCALE).partition([2] * K))
    if ep.push is not None and np.any(ep.push):  # the push on the pelvis, an arrow pointing into it
        push = np.repeat(ep.push, T, axis=0)[ticks] / PUSH_SCALE
        path = f"{world}/forces/push"
        rec.log(path, rr.Arrows3D.from_fields(colors=[(240, 170, 20)], radii=[0.012]), static=True)
        rec.send_columns(path, indexes=times, columns=rr.Arrows3D.columns(origins=base_p - push, vectors=push).partition([1] * K))

    # time series: state at the 3D frame rate, per-step quantities at 40 Hz
    plots = f"{prefix}/plots"
    _series(rec, f"{plots}/base_vx/measured", times, flat(ep.qvel)[ticks, 0])
    _series(rec, f"{plots}/base_vx/command", times, np.full(K, ep.cmd_vx))
    _series(rec, f"{plots}/base_z/measured", times, qpos[:, 2])
    _series(rec, f"{plots}/base_z/reference", times, ref[:, BASE_Z])
    _series(rec, f"{plots}/phi/left", times, ref[:, PHI][:, 0], color=(80, 120, 200))
    _series(rec, f"{plots}/phi/right", times, ref[:, PHI][:, 1], color=(200, 90, 80))
    for k, side in enumerate(("left", "right")):
        _series(rec, f"{plots}/grf_z/{side}_measured", times, grf[:, 3 * k + 2])
        _series(rec, f"{plots}/grf_z/{side}_f_ref", times, ref[:, F_REF][:, 3 * k + 2])
    steps = np.arange(S)
    step_times = _times(steps * T * dt, steps, extra_times)
    _series(rec, f"{plots}/reward/total", step_times, ep.reward)
    for k, v in ep.terms.items():
        _series(rec, f"{plots}/reward/r_{k}", step_times, v)
    names = action_names or [str(i) for i in range(ep.actions.shape[1])]
    for i, name in enumerate(names):
        _series(rec, f"{plots}/action/{i}_{name}", step_times, ep.actions[:, i])
    return K


LAYOUTS = ("plots", "3d")  # the 3D scene beside its main time series | the 3D scene alone
OPEN_AT = ("start", "end")  # where the viewer opens a recording: playing from its start | on its last frame
PELVIS = "cassie-pelvis"  # the body the 3D view's eye follows
# where the eye sits and looks, relative to the pelvis (world axes: x forward, y left, z up)
EYES = {"side": ((0.9, -2.4, 0.45), (0.2, 0.0, -0.4)),  # from the right, a little ahead: the gait
        "behind": ((-2.6, -0.5, 0.6), (0.3, 0.0, -0.3))}  # from behind: lateral sway and pushes


def follow_eye(world: str, start=None, eye: str = "side") -> rrb.EyeControls3D:
    """An eye that follows the pelvis of the robot under ``world``, from one of ``EYES``
    (``start``: the pelvis position at the frame the viewer opens on, where the eye begins)."""
    if eye not in EYES:
        raise ValueError(f"unknown rerun eye {eye!r}; valid: {', '.join(EYES)}")
    x, y, z = (0.0, 0.0, 0.9) if start is None else (float(v) for v in start)
    (px, py, pz), (lx, ly, lz) = EYES[eye]
    return rrb.EyeControls3D(tracking_entity=f"{world}/robot/{PELVIS}", position=(x + px, y + py, z + pz),
                             look_target=(x + lx, y + ly, z + lz))


def episode_blueprint(prefixes: list[str], names: list[str] | None = None, starts=None,
                      layout: str = "plots", open_at: str = "start", eye: str = "side") -> rrb.Blueprint:
    """One tab per episode: the 3D scene, its eye following the pelvis from ``eye`` (``starts``:
    each episode's pelvis position at the frame the viewer opens on), beside its main time series (``layout="plots"``) or
    alone (``"3d"``).
    ``open_at``: ``start`` (the viewer plays from the first frame) or ``end`` (it shows the last:
    an episode cut at a moment, e.g. during a push, for a picture)."""
    if layout not in LAYOUTS:
        raise ValueError(f"unknown rerun layout {layout!r}; valid: {', '.join(LAYOUTS)}")
    if open_at not in OPEN_AT:
        raise ValueError(f"unknown rerun opening {open_at!r}; valid: {', '.join(OPEN_AT)}")
    tabs = []
    for i, p in enumerate(prefixes):
        view = rrb.Spatial3DView(origin=f"{p}/world", name="3D",
                                 eye_controls=follow_eye(f"{p}/world", None if starts is None else starts[i], eye))
        name = names[i] if names else p
        if layout == "3d":
            tabs.append(rrb.Horizontal(view, name=name))
            continue
        plots = [rrb.TimeSeriesView(origin=f"{p}/plots/{k}", name=k)
                 for k in ("base_vx", "base_z", "phi", "grf_z", "reward", "action")]
        tabs.append(rrb.Horizontal(view, rrb.Vertical(*plots[:3]), rrb.Vertical(*plots[3:]), column_shares=[3, 2, 2],
                                   name=name))
    collapse = layout == "3d"
    # a time panel given here replaces the one collapse_panels would collapse, so it says so itself
    panels = [rrb.TimePanel(play_state="following", state="collapsed" if collapse else None)] if open_at == "end" else []
    return rrb.Blueprint(rrb.Tabs(*tabs), *panels, collapse_panels=collapse)
