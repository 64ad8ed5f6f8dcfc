"""The README and docs/ as a reader meets them: every relative link and image resolves,
and every command shown in a ``bash`` block still runs.

- ``python -m tsloco.train`` / ``tsloco.eval`` (Hydra apps): the command's own entry point
  with ``--cfg job`` and the same overrides, placeholders filled in and a sweep reduced to its
  first value (Hydra takes ``--cfg`` only outside a multirun).
- Every other ``python -m tsloco.<cmd>`` and ``python analysis/<script>.py``: its ``--help``
  (after the command's positional words, so a subcommand's own help), and every ``--option``
  and ``key=`` the documented command uses must appear in that help.

All in this process, through the same ``main`` / ``__main__`` a shell would run, so a renamed
option or a removed choice breaks this test, not a reader.
"""

from __future__ import annotations

import contextlib
import io
import pathlib
import re
import runpy
import shlex
import sys
import warnings

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
HYDRA_APPS = {"tsloco.train", "tsloco.eval"}
# Placeholders of the docs and what stands in for them here (committed runs)
PLACEHOLDERS = {"<run>": "runs/task_fast_step_s0", "<sweep>": "runs", "<name>": "task_fast_step_s0",
                "<N>": "10", "<arm>": "walk", "<file>": "train"}
_LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _rel(path: pathlib.Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: markup dropped, lower case, punctuation removed, spaces to '-'."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    text = text.replace("`", "").replace("*", "").strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(page: pathlib.Path) -> set[str]:
    seen, out, fence = {}, set(), False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            fence = not fence
        elif not fence and re.match(r"#{1,6} ", line):
            slug = _slug(line.lstrip("#"))
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _prose(page: pathlib.Path) -> str:
    """The page without its fenced code blocks and inline code (links there are not links)."""
    text = re.sub(r"^```.*?^```", "", page.read_text(), flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def test_pages_exist():
    names = {_rel(p) for p in PAGES}
    for page in ("docs/results.md", "docs/training.md", "docs/evaluation.md", "docs/model-and-control.md",
                 "docs/references.md", "docs/performance.md"):
        assert page in names


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_every_relative_link_and_image_resolves(page):
    broken = []
    for target in _LINK.findall(_prose(page)):
        if re.match(r"[a-z]+:", target):  # http(s), mailto: not checked offline
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            broken.append(f"{target}: {dest} does not exist")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{target}: no heading with anchor #{anchor} in {_rel(dest)}")
    assert not broken, f"{_rel(page)}:\n" + "\n".join(broken)


def _commands() -> list[tuple[str, int, str]]:
    """(page, line number, command) of every python command in a ``bash`` block."""
    out = []
    for page in PAGES:
        block = False
        for i, line in enumerate(page.read_text().splitlines(), 1):
            if line.startswith("```"):
                block = not block and line.strip() == "```bash"
            elif block and line.strip().startswith(("python -m tsloco.", "python analysis/")):
                out.append((_rel(page), i, line.strip()))
    return out


COMMANDS = _commands()


def _words(command: str) -> list[str]:
    for k, v in PLACEHOLDERS.items():
        command = command.replace(k, v)
    return shlex.split(command, comments=True)[1:]  # without "python"


def _first_of_sweep(arg: str) -> str:
    """``key=A..B`` / ``key=range(..)`` / ``key=a,b`` as its first value (one job of the sweep)."""
    key, eq, value = arg.partition("=")
    if not eq or value.startswith(("[", "{")):
        return arg
    from tsloco.train import _sweep_values

    m = re.fullmatch(r"(-?\d+)\.\.(-?\d+)", value)
    return f"{key}={m.group(1) if m else _sweep_values(value)[0]}"


@contextlib.contextmanager
def _argv(argv: list[str]):
    from hydra.core.global_hydra import GlobalHydra

    old = sys.argv
    sys.argv = argv
    GlobalHydra.instance().clear()
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            yield out
    finally:
        sys.argv = old
        GlobalHydra.instance().clear()


def _run_module(target: str, argv: list[str]) -> tuple[int, str]:
    """Run ``python -m target`` or ``python target.py`` with ``argv`` here; (exit code, output)."""
    code = 0
    with _argv([target, *argv]) as out:
        try:
            if target.endswith(".py"):
                runpy.run_path(str(ROOT / target), run_name="__main__")
            else:
                with warnings.catch_warnings():  # "found in sys.modules": a module this test imported too
                    warnings.simplefilter("ignore", RuntimeWarning)
                    runpy.run_module(target, run_name="__main__", alter_sys=True)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            if not isinstance(exc.code, int) and exc.code is not None:
                print(exc.code, file=out)
    return code, out.getvalue()


_HELP: dict[tuple, tuple[int, str]] = {}


@pytest.mark.parametrize("page,line,command", COMMANDS, ids=[f"{p}:{n}" for p, n, _ in COMMANDS])
def test_documented_command_runs(page, line, command, monkeypatch):
    monkeypatch.chdir(ROOT)
    words = _words(command)
    if words[0] == "-m":
        target, args = words[1], words[2:]
    else:
        target, args = words[0], words[1:]
    if target in HYDRA_APPS:
        if "--help" in args:
            code, out = _run_module(target, args)
            assert code == 0 and "Common keys" in out, f"{page}:{line}: {command}\n{out[-2000:]}"
            return
        job = [_first_of_sweep(a) for a in args if a not in ("-m", "--multirun")]
        code, out = _run_module(target, [*job, "--cfg", "job"])
        assert code == 0, f"{page}:{line}: {command}\n -> {' '.join(job)} --cfg job:\n{out[-3000:]}"
        assert "action:" in out  # the composed configuration was printed
        return
    positional = []
    for a in args:
        if a.startswith("-") or "=" in a:
            break
        positional.append(a)
    key = (target, tuple(positional))
    if key not in _HELP:
        _HELP[key] = _run_module(target, [*positional, "--help"])
    code, help_text = _HELP[key]
    assert code == 0, f"{page}:{line}: {' '.join([target, *positional])} --help failed:\n{help_text[-2000:]}"
    used = [a.split("=", 1)[0] for a in args if a.startswith("--")]
    used += [a.split("=", 1)[0] + "=" for a in args if not a.startswith("-") and "=" in a]
    missing = [u for u in used
               if not re.search(rf"(?<![\w-]){re.escape(u)}" + ("" if u.endswith("=") else r"(?![\w-])"), help_text)]
    assert not missing, f"{page}:{line}: {command}: {missing} not in its --help:\n{help_text[-2000:]}"


def test_the_commands_are_found():
    """The extraction itself: the README's commands are among them (a change of the fences
    would otherwise leave this test checking nothing)."""
    readme = [c for p, _, c in COMMANDS if p == "README.md"]
    assert any(c.startswith("python -m tsloco.train") for c in readme)
    assert any(c.startswith("python -m tsloco.eval") for c in readme)
    assert len(COMMANDS) >= 20


def test_a_renamed_option_is_caught(monkeypatch):
    """The check fails for an option a script does not have, and for a bad Hydra override."""
    monkeypatch.chdir(ROOT)
    code, help_text = _run_module("analysis/noise_coverage.py", ["--help"])
    assert code == 0 and "--samples" in help_text and "--no-such-option" not in help_text
    code, out = _run_module("tsloco.train", ["env.no_such_key=1", "--cfg", "job"])
    assert code != 0 and "no_such_key" in out


# A page describes what exists, not the story of its own making: no dates (they belong in
# CHANGELOG.md), no issue numbers, no work periods, no machines that were lost (a run's
# history is its runs/<name>/manifest.json). Fenced code blocks are not checked.
NARRATIVE = [
    r"\b20\d\d-\d\d-\d\d\b",                                   # an ISO date
    r"\bissues?\s+#?\d+",                                      # "issue 24"
    r"(?<![\w/#&])#\d+(?![\w-])",                              # "#47" (not an anchor "#1-sample-...")
    r"\bsessions?\b",
    r"\bso\s+far\b",
    r"\btoday(?:'s)?\b",
    r"\byesterday\b",
    r"\b(?:last|to)night\b|\blast\s+night\b",
    r"\bthis\s+(?:morning|afternoon|evening|week)\b",
    r"\bstill\s+to\s+(?:run|come|do)\b",
    r"\bin\s+progress\b",
    r"\bnot\s+yet\b",
    r"\bnot\s+on\s+this\s+machine\b",
    r"\b(?:was|were)\s+lost\b",
    r"\bwent\s+with\s+(?:the|that|its|this)\s+(?:\w+'s\s+)?machine\b",
    r"\bcheckpoints\s+start\s+at\b",
]
# Known and owned elsewhere: README.md's install paragraph (its first lines) dates the first
# compile's timing. Drop the date there, then this entry.
NARRATIVE_KNOWN: set[tuple[str, str]] = set()  # (page, phrase) allowed where it is not narrative


def narrative(text: str) -> list[tuple[int, str]]:
    """(line number, phrase) of every narrative phrase of a markdown text, in order, outside
    fenced code blocks; a phrase may run over a line break."""
    lines, fence = [], False
    for line in text.split("\n"):
        if line.lstrip().startswith("```"):
            fence = not fence
            lines.append("")
        else:
            lines.append("" if fence else line)
    prose = "\n".join(lines)
    found = [(m.start(), m.group(0)) for p in NARRATIVE for m in re.finditer(p, prose, flags=re.I)]
    return [(prose.count("\n", 0, start) + 1, re.sub(r"\s+", " ", phrase)) for start, phrase in sorted(found)]


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_no_page_tells_the_story_of_its_making(page):
    found = [(n, phrase) for n, phrase in narrative(page.read_text()) if (_rel(page), phrase) not in NARRATIVE_KNOWN]
    assert not found, "narrative in the docs (dates go to CHANGELOG.md, a run's history to its manifest.json):\n" + \
        "\n".join(f"{_rel(page)}:{n}: {phrase!r}" for n, phrase in found)


def test_narrative_is_caught():
    """The check itself: it finds dated headings, issue numbers and work periods, with their
    line, in prose and across a line break, and leaves code blocks and anchors alone."""
    text = ("# Results\n\n## Measured 2026-12-18\n\nAs issue 24 says, so\nfar the run (#47) was lost.\n"
            "See [claim 1](#1-sample-efficiency).\n```bash\npython analysis/x.py   # 2026-12-18, issue 3\n```\n"
            "Its checkpoints start at it 600, not on this machine; this session.\n")
    assert narrative(text) == [(3, "2026-12-18"), (5, "issue 24"), (5, "so far"), (6, "#47"), (6, "was lost"),
                               (11, "checkpoints start at"), (11, "not on this machine"), (11, "session")]
    assert narrative("The five seeds per space, 2.64 ± 0.33 M samples ([table](#the-table)).\n") == []


def test_changelog():
    """CHANGELOG.md: dated sections, newest first, one line per change, no issue numbers."""
    text = (ROOT / "CHANGELOG.md").read_text()
    dates = re.findall(r"^## (20\d\d-\d\d-\d\d)$", text, flags=re.M)
    assert dates and dates == sorted(set(dates), reverse=True)
    body = text[text.index("\n## "):]
    assert all(line.startswith(("## ", "- ")) for line in body.splitlines() if line.strip())
    assert not re.search(r"\bissues?\s+#?\d+|(?<![\w/#&])#\d+(?![\w-])", text, flags=re.I)
