"""The first compile's second processes: which ones ``python -m tsloco.train`` starts before
its imports (``tsloco.env.warmup.prestart``), from its command line and the checkout's cache."""

import pytest

from tsloco.env import warmup


@pytest.fixture
def started(monkeypatch, tmp_path):
    """prestart() in a checkout whose cache is empty (its module moved under ``tmp_path``),
    the processes it would start recorded instead of started."""
    calls = []
    monkeypatch.setattr(warmup, "__file__", str(tmp_path / "env" / "warmup.py"))
    monkeypatch.setattr(warmup, "_helper", lambda part, action: calls.append((part, action)) or object())
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(warmup, "_STARTED", {})
    return calls


@pytest.mark.parametrize("argv, parts", [
    ([], [("resets", "task"), ("law", "task")]),
    (["action=joint", "seed=3"], [("resets", "joint")]),
    (["action=task_ik"], [("resets", "task_ik"), ("law", "task_ik")]),
    (["+experiment=ablate_task_ik"], [("resets", "task")]),  # the experiment may choose the action
    (["+experiment=matched", "action=task"], [("resets", "task"), ("law", "task")]),
    (["resume=runs/some_run", "train.iterations=5"], []),  # the action is the run's
    (["action=torque"], []),  # a bad choice: the command's own error, nothing compiled
    (["--cfg", "job"], []),
])
def test_prestart_starts_what_the_command_line_will_compile(started, argv, parts):
    warmup.prestart(argv)
    assert started == parts
    assert sorted(warmup._STARTED) == sorted(p for p, _ in parts)


def test_prestart_starts_nothing_where_the_loop_is_cached_or_the_cache_moved(monkeypatch, tmp_path):
    calls = []
    monkeypatch.setattr(warmup, "_helper", lambda part, action: calls.append(part) or object())
    monkeypatch.setattr(warmup, "_STARTED", {})
    warmup.prestart(["action=task"])  # this checkout: tests/conftest.py compiled the task loop
    assert calls == []
    monkeypatch.setattr(warmup, "__file__", str(tmp_path / "env" / "warmup.py"))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    warmup.prestart(["action=task"])
    assert calls == []
