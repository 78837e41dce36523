"""sanm_bringup.common.cli: every number option of every tool is checked in one place
(absurd values - nan, inf, 1e300, 1e-300 where it is a rate - are one line naming
the option, exit 2), and what a tool raises is one line, never a traceback
(a closed pipe, a failed write, a bug)."""
from __future__ import annotations

import argparse
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from sanm_bringup.common import cli

#: every command line tool of sanm_bringup (each has parser() and main())
TOOLS = ["run", "demo", "bag_cli", "sweep", "sweep_report", "soak", "team_scenarios", "long_runs", "ros2_verbs"]
#: the tools without a `python -m sanm_bringup.<tool>` of their own: their room
ROOM = {"sweep_report": "sweeps.", "ros2_verbs": "verbs."}
ABSURD = ["nan", "inf", "-inf", "1e300", "-1e300", "abc"]


def _parsers():
    """(tool, parser, prefix args) of every tool and subcommand (nested ones too: ros2 topic echo)."""
    out = []

    def walk(name, ap, prefix):
        out.append((name, ap, prefix))
        for action in ap._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub_name, sub in action.choices.items():
                    walk(f"{name} {sub_name}", sub, prefix + [sub_name])

    for tool in TOOLS:
        walk(tool, importlib.import_module(f"sanm_bringup.{ROOM.get(tool, '')}{tool}").parser(), [])
    return out


def _number_options():
    cases = []
    for tool, ap, prefix in _parsers():
        for action in ap._actions:
            if action.option_strings and getattr(action.type, "__name__", "") in ("int", "float"):
                cases.append((tool, ap, prefix, action))
    return cases


def test_every_tool_uses_the_checked_parser_and_has_number_options():
    parsers = _parsers()
    assert all(isinstance(ap, cli.ArgumentParser) for _t, ap, _p in parsers), \
        [t for t, ap, _p in parsers if not isinstance(ap, cli.ArgumentParser)]
    names = {f"{t} {a.option_strings[0]}" for t, _ap, _p, a in _number_options()}
    assert {"run --duration", "demo --duration", "bag_cli play --rate", "bag_cli play --wait",
            "soak --duration", "sweep --limit", "team_scenarios --radius"} <= names, names


def test_a_number_option_without_bounds_cannot_be_made():
    ap = cli.ArgumentParser(prog="x")
    with pytest.raises(TypeError, match="needs bounds"):
        ap.add_argument("--speed", type=float)


@pytest.mark.parametrize("tool, option", [(t, a.option_strings[0]) for t, _ap, _p, a in _number_options()])
def test_every_number_option_refuses_absurd_values_in_one_line(tool, option, capsys):
    (_t, ap, prefix, action), = [c for c in _number_options() if c[0] == tool and c[3].option_strings[0] == option]
    positional = {"run": ["group_a"], "bag_cli play": ["B"], "sweep": ["unit"], "ros2_verbs topic echo": ["/x"],
                  "ros2_verbs topic hz": ["/x"], "ros2_verbs topic info": ["/x"],
                  "ros2_verbs bag play": ["B"]}.get(tool, [])
    for value in ABSURD + (["1e-300"] if option == "--rate" else []):
        with pytest.raises(SystemExit) as e:
            ap.parse_args(prefix + positional + [option, value])
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert option in err[-1] and "Traceback" not in "\n".join(err), (value, err)


def test_bounded_accepts_what_is_inside():
    f = cli.bounded(float, 0.0, 10.0, open_low=True)
    assert f("10") == 10.0 and f("1e-9") == 1e-9
    for bad in ("0", "10.5", "nan"):
        with pytest.raises(argparse.ArgumentTypeError):
            f(bad)
    assert cli.bounded(int, 1, 3)("2") == 2


def test_guard_turns_errors_into_one_line(capsys, monkeypatch):
    import errno

    def full():
        raise OSError(errno.ENOSPC, "No space left on device", "/data/runs.parquet")
    assert cli.guard("tool", full) == 1
    assert capsys.readouterr().err.strip() == "tool: /data/runs.parquet: No space left on device"

    def bug():
        raise KeyError("x")
    assert cli.guard("tool", bug) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tool: internal error: KeyError")
    monkeypatch.setenv("SANM_TRACEBACK", "1")
    with pytest.raises(KeyError):
        cli.guard("tool", bug)


def test_bag_info_into_a_closed_pipe_ends_quietly(tmp_path):
    """`bag info ... | head` was a BrokenPipeError traceback."""
    from tests.sanm_bringup.test_bag_cli import write_bag
    bag = write_bag(tmp_path / "good")
    r = subprocess.run(f"{sys.executable} -m sanm_bringup.bag_cli info {bag} | true; echo ${{PIPESTATUS[0]}}",
                       shell=True, executable="/bin/bash", capture_output=True, text=True, timeout=120)
    assert "Traceback" not in r.stderr and "Error" not in r.stderr, r.stderr
    assert r.stdout.strip() in ("0", "141"), r.stdout       # 0 if it wrote before `true` was gone


def _into_a_closed_pipe(argv, cwd=None):
    """Run ``argv`` with its stdout a pipe whose reader is already gone (`| head` that has
    exited): every write it makes fails (EPIPE). (returncode, stderr)."""
    import os
    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run(argv, stdout=w, stderr=subprocess.PIPE, text=True, timeout=180, cwd=cwd)
    finally:
        os.close(w)
    return p.returncode, p.stderr


def _closed_pipe_cases(tmp_path_factory=None):
    return [("bag_cli info", ["-m", "sanm_bringup.bag_cli", "info", "{bag}"]),
            ("bag_cli --help", ["-m", "sanm_bringup.bag_cli", "--help"]),
            ("run --print", ["-m", "sanm_bringup.run", "group_b", "--layout", "split", "--print"]),
            ("run --print-params", ["-m", "sanm_bringup.run", "group_b", "--print-params"]),
            ("run --help", ["-m", "sanm_bringup.run", "--help"]),
            ("demo --help", ["-m", "sanm_bringup.demo", "--help"]),
            ("sweep --help", ["-m", "sanm_bringup.sweep", "--help"]),
            ("sweep report --help", ["-m", "sanm_bringup.sweep", "report", "--help"]),
            ("long_runs --help", ["-m", "sanm_bringup.long_runs", "--help"]),
            ("soak --help", ["-m", "sanm_bringup.soak", "--help"]),
            ("team_scenarios", ["-m", "sanm_bringup.team_scenarios", "--out", "{tmp}/teams"]),
            ("ros2 bag info", ["-m", "sanm_bringup.verbs.ros2_verbs", "bag", "info", "{bag}"]),
            ("ros2 --help (the shim)", ["{shim}", "--help"])]


@pytest.mark.parametrize("name, args", _closed_pipe_cases(), ids=[c[0] for c in _closed_pipe_cases()])
def test_every_tool_into_a_closed_pipe_ends_quietly(name, args, tmp_path):
    """`<tool> ... | head`: a reader that went away ends the tool with nothing on stderr
    (no BrokenPipeError traceback, no "Exception ignored" from the interpreter's exit) and
    141, as a shell reports a process ended by SIGPIPE - its output and --help alike (argparse
    drops a failed write of its help itself: 0 then)."""
    from tests.sanm_bringup.test_bag_cli import write_bag
    bag = write_bag(tmp_path / "good")
    shim = Path(__file__).resolve().parents[2] / "scripts" / "ros2_run_shim.py"
    argv = [a.format(bag=bag, tmp=tmp_path, shim=shim) for a in args]
    code, err = _into_a_closed_pipe([sys.executable] + argv, cwd=tmp_path)
    assert err == "" and code in ((0, cli.CLOSED_PIPE) if "--help" in argv else (cli.CLOSED_PIPE,)), \
        (code, err[-2000:])


def test_progress_is_redrawn_on_a_terminal_and_a_line_every_few_seconds_elsewhere():
    import io
    t = [0.0]
    tty = io.StringIO()
    p = cli.Progress(tty, tty=True, clock=lambda: t[0])
    for k in range(5):
        t[0] += 0.1
        p.update(f"  sim {k:6.2f}/30 s")
    p.line("[1/2] done")
    p.update("x")
    p.end()
    assert tty.getvalue() == ("\r  sim   0.00/30 s" + "".join(f"\r  sim {k:6.2f}/30 s" for k in range(1, 5))
                              + "\r[1/2] done       \n" + "\rx" + "\n")
    log = io.StringIO()
    p = cli.Progress(log, tty=False, every=2.0, clock=lambda: t[0])
    for k in range(50):                  # 5 s of updates every 0.1 s
        t[0] = 10.0 + k / 10
        p.update(f"  sim {k:6.2f}/30 s   ")
    p.line("[1/2] done")
    p.end()
    lines = log.getvalue().split("\n")
    assert "\r" not in log.getvalue()
    assert lines == ["  sim   0.00/30 s", "  sim  20.00/30 s", "  sim  40.00/30 s", "[1/2] done", ""], lines


def test_no_tool_draws_a_carriage_return_but_through_progress():
    """A "\\r" in any string of the project's sources outside cli.Progress (and protocol
    bytes) would be a progress line drawn by hand again: on a pipe, one endless line."""
    import io
    import re
    import tokenize
    root = Path(__file__).resolve().parents[2]
    cr = re.compile(r"(?<!\\)\\r(?!\\n)")          # a carriage return escape, not of a CRLF
    hits = []
    for f in sorted(list((root / "src").rglob("*.py")) + list((root / "studies").glob("*.py"))
                    + list((root / "bench").glob("*.py"))):
        for tok in tokenize.generate_tokens(io.StringIO(f.read_text()).readline):
            if tok.type == tokenize.STRING and cr.search(tok.string):
                hits.append((str(f.relative_to(root)), tok.start[0]))
    assert {h[0] for h in hits} == {"src/sanm_bringup/sanm_bringup/common/cli.py"} and len(hits) == 2, hits


# --- studies/: every study is `python studies/<name>.py [--help]` on the same checked parser ---

STUDIES_DIR = Path(__file__).resolve().parents[2] / "studies"
STUDIES = sorted(p.stem for p in STUDIES_DIR.glob("*.py") if not p.stem.startswith("_"))


def _study(name):
    if str(STUDIES_DIR) not in sys.path:
        sys.path.insert(0, str(STUDIES_DIR))        # as `python studies/<name>.py` has it (for _study)
    return importlib.import_module(name)


def test_the_studies_are_found():
    assert {"margins", "sanm_tuning", "sanm_tradeoff", "closed_loop", "delay_tolerance", "link_study", "link_diagnosis",
            "long_run", "paper_printed", "prediction_correction", "slack_limits", "slack_scenarios",
            "team_study"} <= set(STUDIES), STUDIES


@pytest.mark.parametrize("name", STUDIES)
def test_every_study_uses_the_checked_parser_and_refuses_absurd_numbers_in_one_line(name, capsys):
    ap = _study(name).parser()
    assert isinstance(ap, cli.ArgumentParser), name
    positional = ["studies/sanm_candidates.yaml"] if name == "sanm_tuning" else []
    for action in ap._actions:
        if action.option_strings and getattr(action.type, "__name__", "") in ("int", "float"):
            with pytest.raises(SystemExit) as e:
                ap.parse_args(positional + [action.option_strings[0], "nan"])
            assert e.value.code == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert action.option_strings[0] in err[-1] and "Traceback" not in "\n".join(err), (name, err)


@pytest.mark.parametrize("name", STUDIES)
def test_every_study_answers_help(name):
    r = subprocess.run([sys.executable, str(STUDIES_DIR / f"{name}.py"), "--help"], capture_output=True,
                       text=True, timeout=120, cwd=STUDIES_DIR.parent)
    assert r.returncode == 0 and r.stdout.startswith(f"usage: studies/{name}.py"), (r.stdout[-500:], r.stderr[-2000:])


@pytest.mark.parametrize("name", STUDIES)
def test_every_study_into_a_closed_pipe_ends_quietly(name):
    code, err = _into_a_closed_pipe([sys.executable, str(STUDIES_DIR / f"{name}.py"), "--help"], cwd=STUDIES_DIR.parent)
    assert err == "" and code in (0, cli.CLOSED_PIPE), (code, err[-2000:])


@pytest.mark.parametrize("name", STUDIES)
def test_every_study_writes_under_reports_unless_told(name):
    """A study's default --out / --figure is under reports/studies/ (not versioned): the
    files the docs quote are written only when named (`--out docs/results/...`)."""
    root = STUDIES_DIR.parent.resolve()
    for action in _study(name).parser()._actions:
        if action.option_strings and action.option_strings[0] in ("--out", "--figure") \
                and action.default not in (None, "-"):
            rel = Path(action.default).resolve().relative_to(root)
            assert rel.parts[:2] == ("reports", "studies"), (name, action.option_strings[0], rel)


def test_the_docs_regenerate_each_quoted_file_by_naming_it():
    """docs/results.md's table of the studies: a command whose row says it writes a file of
    docs/results/ or docs/figures/ names that file as its --out / --figure (the default
    goes to reports/studies/)."""
    import re
    text = (STUDIES_DIR.parent / "docs" / "results.md").read_text()
    rows = [ln for ln in text.splitlines() if ln.startswith("| `python studies/")]
    assert len(rows) >= 10, rows
    checked = 0
    for row in rows:
        cmd, writes = [c.strip() for c in row.strip("|").split("|")[:2]]
        for f in re.findall(r"\(results/([\w./-]+)\)", writes):
            assert f"--out docs/results/{f}" in cmd, row
            checked += 1
        for f in re.findall(r"`docs/figures/([\w./-]+)`", writes):
            assert f"--figure docs/figures/{f}" in cmd, row
            checked += 1
    assert checked >= 10
