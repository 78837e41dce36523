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
