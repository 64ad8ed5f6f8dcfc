"""Cassie models built from MuJoCo Menagerie's ``agility_cassie`` with ``mujoco.MjSpec``.

Paper: "Robot model for control" (the robot) and the authors' simulator (actuator
model, see :mod:`tsloco.sim.actuator`). Conventions (shared notes, "Frames and points"):

* a sole-midpoint site per foot (``left-foot-sole`` / ``right-foot-sole``), x forward
  and z up when the foot is flat; foot positions, Jacobians, orientations and GRF
  points all use it;
* variants (``sim`` config group): ``floor`` (Cassie on a plane), ``hung`` (pelvis
  welded in the air, feet free: controller tests as OSU does on hardware) and
  ``held`` (pelvis welded at standing height over the floor: force tests).

The weld keeps the floating base and every index identical across variants, so the
same state read-out, dynamics and controllers run on all three.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import numpy as np

MENAGERIE_NAME = "agility_cassie"
SIDES = ("left", "right")
FOOT_SITES = ("left-foot-sole", "right-foot-sole")
PELVIS = "cassie-pelvis"
VARIANTS = ("floor", "hung", "held")
# Standing pelvis height of the Menagerie keyframe ``home`` (soles touch the floor).
HOME_PELVIS_Z = 1.0059301


class ModelNotFoundError(RuntimeError):
    """The Cassie model could not be obtained from mujoco-menagerie."""


@dataclass(frozen=True)
class SimVariant:
    """Which scene to build (mirrors ``conf/sim/*.yaml``).

    ``weld_height``: pelvis height the weld holds (hung/held; ``None`` = the
    variant's default: 1.5 m hung, the home standing height held).
    ``weld_solref``: the weld's MuJoCo solref (time constant, damping ratio);
    the stiffest stable value at 2 kHz is 2 timesteps.
    ``floor_friction``: the ground's sliding friction coefficient for every contact with
    it (``None`` = the MJCF's, 1.0); the floor then has contact priority, so its value is
    the contact's whatever the foot geoms say.
    """

    name: str = "floor"
    weld_height: float | None = None
    weld_solref: tuple[float, float] = (0.001, 1.0)
    floor_friction: float | None = None

    def __post_init__(self):
        if self.name not in VARIANTS:
            raise ValueError(f"unknown sim variant {self.name!r}; valid: {', '.join(VARIANTS)}")
        if self.floor_friction is not None and not float(self.floor_friction) > 0:
            raise ValueError(f"sim.floor_friction must be > 0 or null, got {self.floor_friction}")

    @property
    def height(self) -> float:
        if self.weld_height is not None:
            return float(self.weld_height)
        return 1.5 if self.name == "hung" else HOME_PELVIS_Z


def cassie_spec() -> mujoco.MjSpec:
    """The Menagerie scene (Cassie + floor) as an editable spec.

    Raises :class:`ModelNotFoundError` naming ``MENAGERIE_ROOT`` when the model is
    neither cached nor downloadable (offline machines).
    """
    try:
        import mujoco_menagerie
    except ImportError as exc:  # pragma: no cover - dependency of the package
        raise ModelNotFoundError("the 'mujoco-menagerie' package is not installed") from exc
    try:
        return mujoco_menagerie.get(MENAGERIE_NAME).spec("scene")
    except Exception as exc:
        root = os.environ.get("MENAGERIE_ROOT")
        where = (f"MENAGERIE_ROOT={root!r} does not hold a usable {MENAGERIE_NAME}/ folder"
                 if root else "MENAGERIE_ROOT is not set and the download failed (offline?)")
        raise ModelNotFoundError(
            f"cannot load Cassie ({MENAGERIE_NAME}) through mujoco-menagerie: {where}. "
            f"Set MENAGERIE_ROOT to a directory containing {MENAGERIE_NAME}/ "
            f"(e.g. a Menagerie checkout) or connect to the internet. Cause: {exc}") from None


def _add_sole_sites(spec: mujoco.MjSpec) -> None:
    """Add a site at the midpoint of each foot's sole (bottom of the foot capsule).

    The foot collision capsule lies along the sole; the site sits one radius below
    its axis midpoint, x pointing to the toe, z normal to the sole (up when flat).
    """
    for side in SIDES:
        body = spec.body(f"{side}-foot")
        caps = [g for g in body.geoms if g.type == mujoco.mjtGeom.mjGEOM_CAPSULE]
        if len(caps) != 1:
            raise ModelNotFoundError(f"expected one collision capsule on {side}-foot")
        a, b = np.array(caps[0].fromto[:3]), np.array(caps[0].fromto[3:])
        radius = caps[0].size[0]
        x = a - b  # the fromto runs heel-ward in the Menagerie model (checked at 'home')
        x /= np.linalg.norm(x)
        z = np.array([-x[1], x[0], 0.0])  # in-plane normal of the sole, pointing up
        y = np.cross(z, x)
        mat = np.column_stack([x, y, z])
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, mat.ravel())
        body.add_site(name=f"{side}-foot-sole", pos=(a + b) / 2 - radius * z, quat=quat,
                      size=[0.01, 0.01, 0.01], group=4)


def _add_grf_sensors(spec: mujoco.MjSpec) -> None:
    """A net contact-force sensor per foot (floor → foot, world frame): the GRF.

    MuJoCo's ``contact`` sensor with ``reduce="netforce"`` sums the matched contacts
    into one wrench in the global frame; it is computed with the constraint forces
    (acceleration stage), so after each step it holds that step's GRF. Simulator
    side only; tests compare it with a sum over ``mjData.contact``.
    """
    for side in SIDES:
        spec.add_sensor(name=f"{side}-foot-grf", type=mujoco.mjtSensor.mjSENS_CONTACT,
                        objtype=mujoco.mjtObj.mjOBJ_GEOM, objname="floor",
                        reftype=mujoco.mjtObj.mjOBJ_BODY, refname=f"{side}-foot",
                        intprm=[1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE), 3, 1])  # force, netforce, 1 slot


def _add_weld(spec: mujoco.MjSpec, variant: SimVariant) -> None:
    """Weld the pelvis to the world at ``variant.height`` (hung / held)."""
    pelvis = spec.body(PELVIS)
    pelvis.pos = [0.0, 0.0, variant.height]  # qpos0 of the free joint: the weld's relpose
    spec.add_equality(name="pelvis-weld", type=mujoco.mjtEq.mjEQ_WELD,
                      objtype=mujoco.mjtObj.mjOBJ_BODY, name1=PELVIS,
                      solref=list(variant.weld_solref), solimp=[0.99, 0.999, 0.001, 0.5, 2])
    for key in spec.keys:
        qpos = np.array(key.qpos)
        qpos[2] = variant.height
        key.qpos = qpos


def build_spec(variant: SimVariant | str = "floor") -> mujoco.MjSpec:
    """The edited spec of a variant (``floor``, ``hung`` or ``held``)."""
    variant = SimVariant(variant) if isinstance(variant, str) else variant
    spec = cassie_spec()
    spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE  # efc_J as a dense (nefc × nv) array
    _add_sole_sites(spec)
    _add_grf_sensors(spec)
    if variant.name != "floor":
        _add_weld(spec, variant)
    if variant.name == "hung":
        for geom in spec.worldbody.geoms:  # nothing to touch: the feet hang free
            geom.contype, geom.conaffinity = 0, 0
    if variant.floor_friction is not None:
        floor = spec.geom("floor")
        floor.priority = 1  # a contact with the floor takes the floor's friction
        floor.friction = [float(variant.floor_friction), *list(floor.friction)[1:]]
    return spec


def build_model(variant: SimVariant | str = "floor") -> mujoco.MjModel:
    """Compile a Cassie variant. Indices (qpos, dofs, motors) are the same for all."""
    return build_spec(variant).compile()


def robot_model() -> mujoco.MjModel:
    """The robot alone (no floor, no weld): what a controller's model knows."""
    return build_model("floor")


def robot_mass(m: mujoco.MjModel) -> float:
    """The robot's total mass (kg): the subtree of the pelvis, the root of its body tree."""
    return float(m.body_subtreemass[m.body(PELVIS).id])
