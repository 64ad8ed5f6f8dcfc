"""Cassie's visual geometry and kinematics for logging.

The meshes are those of MuJoCo Menagerie's ``agility_cassie`` (its OBJ files under
``assets/``), read from the compiled model (``mesh_vert`` / ``mesh_face`` are in
each geom's frame); each visual geom (group 2) becomes one static ``Mesh3D`` under
its body's entity, posed by a static transform (the geom's pose in the body), so a
rollout only logs one world pose per body and frame. Colors: pelvis grey, left leg
blue, right leg red (the meshes' texture is not used).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from tsloco.robot.model import FOOT_SITES
from tsloco.robot.state import heading_rotation

VISUAL_GROUP = 2
COLORS = {"left": (80, 120, 200, 255), "right": (200, 90, 80, 255), "": (150, 150, 155, 255)}


@dataclass
class VisualGeom:
    body: str
    name: str
    pos: np.ndarray  # geom pose in its body (3,), quaternion w x y z (4,)
    quat: np.ndarray
    vertices: np.ndarray  # (V, 3) float32, geom frame
    faces: np.ndarray  # (F, 3) uint32
    normals: np.ndarray  # (V, 3) float32
    color: tuple


def body_names(m: mujoco.MjModel) -> list[str]:
    """Body names, index = body id (``world`` first)."""
    return [m.body(b).name for b in range(m.nbody)]


def vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals of a triangle mesh (unit length)."""
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    out = np.zeros_like(v)
    for k in range(3):
        np.add.at(out, f[:, k], n)
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return (out / np.where(norm > 0, norm, 1.0)).astype(np.float32)


def visual_geoms(m: mujoco.MjModel) -> list[VisualGeom]:
    """The model's visual meshes (group 2), one entry per geom."""
    names = body_names(m)
    out = []
    for g in range(m.ngeom):
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH or m.geom_group[g] != VISUAL_GROUP:
            continue
        k = m.geom_dataid[g]
        va, vn, fa, fn = m.mesh_vertadr[k], m.mesh_vertnum[k], m.mesh_faceadr[k], m.mesh_facenum[k]
        v = np.asarray(m.mesh_vert[va:va + vn], np.float32)
        f = np.asarray(m.mesh_face[fa:fa + fn], np.uint32)
        body = names[m.geom_bodyid[g]]
        side = body.split("-")[0] if body.split("-")[0] in ("left", "right") else ""
        out.append(VisualGeom(body, m.geom(g).name or f"geom{g}", m.geom_pos[g].copy(), m.geom_quat[g].copy(),
                              v, f, vertex_normals(v, f), COLORS[side]))
    if not out:
        raise ValueError("the model has no visual meshes (geom group 2): is it Menagerie's agility_cassie?")
    return out


def heading_rotations(quat: np.ndarray) -> np.ndarray:
    """(K, 3, 3) rotations W←H (pelvis yaw only) from base quaternions (K, 4) w x y z."""
    return heading_rotation(np.atleast_2d(quat))


def heading_to_world(base_pos: np.ndarray, base_quat: np.ndarray, x_h: np.ndarray) -> np.ndarray:
    """Points (K, n, 3) given relative to the pelvis in H → world (K, n, 3)."""
    R = heading_rotations(base_quat)
    return base_pos[:, None, :] + np.einsum("kij,knj->kni", R, x_h)


def rotate_heading(base_quat: np.ndarray, v_h: np.ndarray) -> np.ndarray:
    """Vectors (K, n, 3) in H → world directions (K, n, 3)."""
    return np.einsum("kij,knj->kni", heading_rotations(base_quat), v_h)


class Kinematics:
    """Forward kinematics of logged ``qpos`` rows on a scratch ``MjData``."""

    def __init__(self, m: mujoco.MjModel):
        self.m = m
        self.d = mujoco.MjData(m)
        self.sites = np.array([m.site(s).id for s in FOOT_SITES])

    def __call__(self, qpos: np.ndarray):
        """(body xpos (K, nbody, 3), body xquat (K, nbody, 4) w x y z, soles (K, 2, 3) world)."""
        qpos = np.atleast_2d(qpos)
        K, m, d = len(qpos), self.m, self.d
        xpos, xquat, soles = np.empty((K, m.nbody, 3)), np.empty((K, m.nbody, 4)), np.empty((K, 2, 3))
        for k in range(K):
            d.qpos[:] = qpos[k]
            mujoco.mj_kinematics(m, d)
            xpos[k], xquat[k], soles[k] = d.xpos, d.xquat, d.site_xpos[self.sites]
        return xpos, xquat, soles

    def feet_in_heading(self, qpos: np.ndarray) -> np.ndarray:
        """Measured feet (sole sites) relative to the pelvis, heading frame: (K, 2, 3)."""
        _, _, soles = self(qpos)
        qpos = np.atleast_2d(qpos)
        R = heading_rotations(qpos[:, 3:7])
        return np.einsum("kji,knj->kni", R, soles - qpos[:, None, 0:3])
