"""libmujoco's C functions for numba-compiled code, and raw pointers into ``mjData``.

The compiled 2 kHz loop (:mod:`tsloco.sim.batch`) and the compiled loop closure
(:mod:`tsloco.dynamics.mujoco_closure`) call MuJoCo by symbol name (so numba caches
them); ``mjModel*`` / ``mjData*`` / ``mjtNum*`` are passed as integers (same ABI).
"""

from __future__ import annotations

import ctypes
import os

import llvmlite.binding
import mujoco
from numba.core import types
from numba.extending import intrinsic


def _libmujoco_path() -> str:
    folder = os.path.dirname(mujoco.__file__)
    name = sorted(f for f in os.listdir(folder) if f.startswith("libmujoco.so"))
    if not name:
        raise RuntimeError(f"libmujoco.so not found in {folder}")
    return os.path.join(folder, name[-1])


# make libmujoco's symbols visible to numba-compiled code (by name, so cacheable)
llvmlite.binding.load_library_permanently(_libmujoco_path())
_mjcb_time = ctypes.c_void_p.in_dll(ctypes.CDLL(_libmujoco_path()), "mjcb_time")
_profiler_clock = [None]  # the clock the bindings installed, once it has been taken out


def profiler_timers(on: bool) -> None:
    """Switch MuJoCo's per-stage profiler timers (``mjData.timer``) on or off, for the
    whole process. The Python bindings install a clock callback (``mjcb_time``) that
    ``mj_step`` calls at the start and end of every stage; nothing in tsloco reads the
    timers, and on this Cassie model the calls cost 5–10 % of a step (measured: 19–24
    against 18.7–21 µs per ``mj_step``), so the 2 kHz loop turns them off
    (:class:`tsloco.sim.batch.BatchLoop`); ``profiler_timers(True)`` restores the clock."""
    if not on and _mjcb_time.value is not None:
        _profiler_clock[0] = _mjcb_time.value
        _mjcb_time.value = None
    elif on and _mjcb_time.value is None and _profiler_clock[0] is not None:
        _mjcb_time.value = _profiler_clock[0]


mj_step1 = types.ExternalFunction("mj_step1", types.void(types.intp, types.intp))
mj_step2 = types.ExternalFunction("mj_step2", types.void(types.intp, types.intp))
mj_kinematics = types.ExternalFunction("mj_kinematics", types.void(types.intp, types.intp))
mj_comPos = types.ExternalFunction("mj_comPos", types.void(types.intp, types.intp))
mj_crb = types.ExternalFunction("mj_crb", types.void(types.intp, types.intp))
mj_forward = types.ExternalFunction("mj_forward", types.void(types.intp, types.intp))
mj_resetDataKeyframe = types.ExternalFunction("mj_resetDataKeyframe", types.void(types.intp, types.intp, types.intc))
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
