"""libmujoco's C functions for numba-compiled code, and raw pointers into ``mjData``.

The compiled 2 kHz loop (:mod:`tsloco.sim.batch`) and the compiled loop closure
(:mod:`tsloco.dynamics.mujoco_closure`) call MuJoCo by symbol name (so numba caches
them); ``mjModel*`` / ``mjData*`` / ``mjtNum*`` are passed as integers (same ABI).
"""

from __future__ import annotations

import os

import llvmlite.binding
import mujoco
from numba.core import types
from numba.extending import intrinsic


def _load_libmujoco() -> None:
    """Make libmujoco's symbols visible to numba-compiled code (by name, so cacheable)."""
    folder = os.path.dirname(mujoco.__file__)
    name = sorted(f for f in os.listdir(folder) if f.startswith("libmujoco.so"))
    if not name:
        raise RuntimeError(f"libmujoco.so not found in {folder}")
    llvmlite.binding.load_library_permanently(os.path.join(folder, name[-1]))


_load_libmujoco()
mj_step1 = types.ExternalFunction("mj_step1", types.void(types.intp, types.intp))
mj_step2 = types.ExternalFunction("mj_step2", types.void(types.intp, types.intp))
mj_kinematics = types.ExternalFunction("mj_kinematics", types.void(types.intp, types.intp))
# mj_objectVelocity(m, d, objtype, objid, res[6], flg_local)
mj_objectVelocity = types.ExternalFunction(
    "mj_objectVelocity", types.void(types.intp, types.intp, types.intc, types.intc, types.intp, types.intc))
# mj_integratePos(m, qpos, qvel, dt): qpos ← qpos ⊕ qvel·dt (quaternion-aware)
mj_integratePos = types.ExternalFunction(
    "mj_integratePos", types.void(types.intp, types.intp, types.intp, types.float64))
OBJ_SITE = int(mujoco.mjtObj.mjOBJ_SITE)


@intrinsic
def as_ptr(typingctx, addr):
    """int address → float64* (for numba.carray over mjData's own memory)."""
    sig = types.CPointer(types.float64)(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen
