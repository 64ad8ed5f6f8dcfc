"""The first run in a checkout compiles the 2 kHz loop: say so, and show its progress.

numba compiles the loop of one action space (:data:`tsloco.sim.batch.RUN`, only that
space's controller law in it), the compiled resets and the observation the first time a
checkout uses them, and caches them in ``tsloco/**/__pycache__``; later processes load them
in about a second. :func:`ensure_compiled` finds out from numba's cache index whether that
is still to come; if so it prints one line saying what compiles, that it happens once, and
about how long it takes, and compiles under a progress bar (elapsed time against that
estimate), on a scratch simulation so that the caller's own simulations are untouched.
Parts of it run in second processes (numba holds the GIL while it compiles): :func:`prestart`
starts them from ``python -m tsloco.train``'s command line before its imports, and
:func:`ensure_compiled` waits for them or starts its own.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

# First compile of each action space's kernels on 2 cores, the compiled resets included (seconds;
# measured with ``python -m tsloco.env.warmup --fresh task joint`` on the idle machine: task
# 55-70 s, joint about 30 s): what the bar counts towards.
EXPECTED_S = {"task": 70, "task_ik": 70, "joint": 35}


def kernels(action: str) -> list:
    """The compiled functions a simulation of ``action`` calls from Python."""
    from tsloco.env.init_state import reset_envs_into
    from tsloco.env.observation import _assemble, _base_pose
    from tsloco.sim.batch import RUN

    return [RUN[action], reset_envs_into, _assemble, _base_pose]


def compile_law(action: str) -> None:
    """Compile (into numba's cache) the controller law of ``action`` for the argument types
    the 2 kHz loop gives it: the same types from Python, so the loop's own compile finds it
    cached."""
    from tsloco.control.laws import MODES, controller_torque_into, controller_work
    from tsloco.dynamics.mujoco_compiled import MjArrays
    from tsloco.sim.batch import BatchLoop

    loop = BatchLoop(1, action, threads=1)
    controller_torque_into(MODES[action], np.zeros(10), np.zeros(10), loop.reference.table[0, 0].copy(),
                           loop.residual[0], MjArrays.of(loop.datas[0]), loop.layout, loop._control_gains,
                           controller_work(loop.layout))


def compile_resets() -> None:
    """Compile (into numba's cache) the resets and the observation: the same for every action
    space."""
    from tsloco.env.init_state import InitialStates
    from tsloco.env.observation import base_pose, observe
    from tsloco.references.table import RefTable
    from tsloco.sim.batch import BatchLoop

    loop = BatchLoop(1, "joint", threads=1)
    _reset_one(InitialStates(loop.m, RefTable.standing(loop.m), np.zeros(6)), loop)
    observe(loop)
    base_pose(loop)


def _reset_one(init, loop) -> None:
    """The compiled resets on ``loop``'s simulation 0 (what compiles them)."""
    init.reset_envs(loop, np.zeros(1, np.int64), np.zeros(1), np.zeros(1), np.zeros((1, 6)))


PARTS = {"law": compile_law, "resets": compile_resets}
_STARTED: dict = {}  # part -> the process prestart() started for it, taken by ensure_compiled


def prestart(argv) -> None:
    """Start the first compile's second processes now, from the command line ``argv`` of
    ``python -m tsloco.train``, so that they compile while this process still imports torch
    and composes its configuration (≈ 8 s on 2 cores). Only where the loop of the action the
    command names (``action=…``, else task space) is not in the checkout's cache; never for a
    resume (its action is in the run) or a relocated cache (``NUMBA_CACHE_DIR``); under an
    experiment without ``action=`` only the resets, which every action space shares. Cheap
    when there is nothing to do: it reads a directory listing, numba is not imported."""
    import pathlib

    if os.environ.get("NUMBA_DISABLE_JIT") == "1" or os.environ.get("NUMBA_CACHE_DIR"):
        return
    if any(a.startswith(("resume=", "--cfg", "-c", "--help", "-h", "--info")) for a in argv):
        return
    named = [a.split("=", 1)[1] for a in argv if a.startswith("action=")]
    action = named[-1] if named else "task"
    if action not in EXPECTED_S:
        return
    pycache = pathlib.Path(__file__).resolve().parents[1] / "sim" / "__pycache__"
    if any(pycache.glob(f"batch._run_{action}-*.nbi")):
        return
    parts = ["resets"]
    if action != "joint" and (named or not any(a.startswith("+experiment") for a in argv)):
        parts.append("law")
    for part in parts:
        proc = _helper(part, action)
        if proc is not None:
            _STARTED[part] = proc


def _helper(part: str, action: str):
    """A second process compiling ``part`` (numba holds the GIL while it compiles, so a
    thread would not run beside the caller's compile), or None where it cannot start."""
    import subprocess

    try:
        return subprocess.Popen([sys.executable, "-m", "tsloco.env.warmup", "--part", part, action],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return None


def cached(dispatcher) -> bool:
    """Whether ``dispatcher`` is compiled in this process or has numba's cache index on disk."""
    if dispatcher.signatures:
        return True
    cache = getattr(dispatcher, "_cache", None)
    path = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
    return bool(path) and os.path.exists(path)


class _ElapsedBar:
    """A tqdm bar of elapsed seconds against an estimate. numba holds the GIL while it
    compiles, so the bar is advanced from numba's own compiler-pass events (a thread would
    seldom run), at most twice a second."""

    def __init__(self, desc: str, expected_s: float):
        from numba.core import event
        from tqdm import tqdm

        self.bar = tqdm(total=int(expected_s), desc=desc, unit="s", file=sys.stderr,
                        bar_format="{desc}: {bar} {elapsed} of about {total} s")
        self.t0 = self.shown = time.monotonic()
        bar = self

        class Tick(event.Listener):
            def on_start(self, ev):
                pass

            def on_end(self, ev):
                now = time.monotonic()
                if now - bar.shown >= 0.5:
                    bar.shown = now
                    bar.bar.n = min(int(now - bar.t0), bar.bar.total)
                    bar.bar.refresh()

        self.listener = Tick()

    def wait(self, *procs) -> None:
        """Wait for the processes ``procs`` (None: nothing to wait for), the bar moving."""
        while any(p is not None and p.poll() is None for p in procs):
            time.sleep(0.25)
            self.bar.n = min(int(time.monotonic() - self.t0), self.bar.total)
            self.bar.refresh()

    def __enter__(self):
        from numba.core import event

        event.register("numba:run_pass", self.listener)
        return self

    def __exit__(self, *exc):
        from numba.core import event

        event.unregister("numba:run_pass", self.listener)
        self.bar.n = self.bar.total
        self.bar.close()


def ensure_compiled(loop, init, helper: bool = True) -> bool:
    """Compile the kernels of ``loop``'s action space (a :class:`~tsloco.sim.batch.BatchLoop`;
    ``init``: its :class:`~tsloco.env.init_state.InitialStates`) if numba has not cached
    them yet, saying so first. Returns whether it compiled.

    The compile uses two processes: a second one compiles the controller law (task spaces)
    or the resets (joint space) while this one compiles the resets or the loop, so that on
    2 cores the wait is about the longest of them, not their sum. Whatever the second
    process has not finished is compiled here (the result is the same either way).
    ``helper=False``: all of it in this process."""
    if os.environ.get("NUMBA_DISABLE_JIT") == "1" or all(cached(k) for k in kernels(loop.action)):
        return False
    from tsloco.env.observation import base_pose, observe
    from tsloco.sim.batch import BatchLoop

    expected = EXPECTED_S.get(loop.action, max(EXPECTED_S.values()))
    print(f"compiling the 2 kHz loop for action={loop.action} (numba): once per checkout, then cached in "
          f"tsloco/**/__pycache__; about {expected} s on 2 cores", file=sys.stderr, flush=True)
    with _ElapsedBar(f"compiling action={loop.action}", expected) as bar:
        scratch = BatchLoop(1, loop.action, loop.variant, loop.gains, loop.act_cfg, loop.reference, threads=1,
                            frame=loop.frame)
        joint = loop.action == "joint"
        started = dict(_STARTED)
        _STARTED.clear()
        if not started and helper and not cached(kernels(loop.action)[0]):
            part = "resets" if joint else "law"
            started = {part: _helper(part, loop.action)}
        if joint:  # the loop here while the resets compile there; then the resets, cached
            scratch.run(None, 1)
            bar.wait(*started.values())
            _reset_one(init, scratch)
        else:  # the resets here (or there) while the law compiles there; then the loop, the law cached
            if "resets" not in started:
                _reset_one(init, scratch)
            bar.wait(*started.values())
            if "resets" in started:
                _reset_one(init, scratch)
            scratch.run(None, 1)
        observe(scratch)
        base_pose(scratch)
    return True


def main(argv=None) -> None:
    """``python -m tsloco.env.warmup [ACTION ...] [--fresh]``: compile (or time the compile of)
    the kernels of these action spaces; ``--fresh`` compiles into an empty cache directory."""
    import argparse
    import tempfile

    p = argparse.ArgumentParser(description=main.__doc__.split("\n\n")[0])
    p.add_argument("actions", nargs="*", default=["task", "joint"], choices=sorted(EXPECTED_S))
    p.add_argument("--fresh", action="store_true", help="time a first compile (empty NUMBA_CACHE_DIR)")
    p.add_argument("--serial", action="store_true", help="compile in this process only (no second process)")
    p.add_argument("--part", choices=sorted(PARTS), help=argparse.SUPPRESS)  # ensure_compiled's second process
    a = p.parse_args(argv)
    if a.part:
        PARTS[a.part](*([a.actions[0]] if a.part == "law" else []))
        return
    if a.fresh:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="tsloco_numba_")
        from numba.core import config

        config.reload_config()
    from tsloco.env.init_state import InitialStates
    from tsloco.references.table import RefTable
    from tsloco.sim.batch import BatchLoop

    for action in a.actions:
        t0 = time.perf_counter()
        loop = BatchLoop(1, action, threads=1)
        ensure_compiled(loop, InitialStates(loop.m, RefTable.standing(loop.m), np.zeros(6)), helper=not a.serial)
        print(f"{action}: {time.perf_counter() - t0:.1f} s", flush=True)


if __name__ == "__main__":
    main()
