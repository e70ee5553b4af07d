import json
import subprocess
import sys

import pytest

from clients.cli import main
from planner.generate import random_problem
from schedule_validator import violations


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "clients.cli", "plan", *args],
                          capture_output=True, text=True, timeout=120)


def problem_file(tmp_path, d: dict) -> str:
    f = tmp_path / "p.json"
    f.write_text(json.dumps(d))
    return str(f)


def test_plan_file_prints_schedule_json(tmp_path, capsys):
    d = random_problem(10, 3, seed=4)
    f = problem_file(tmp_path, d)
    assert main(["plan", f, "--method", "auction"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "auction" and violations(d, out) == []


def test_bad_problem_exits_2_with_the_field_and_no_traceback(tmp_path):
    d = random_problem(4, 2, seed=1)
    d["tasks"][2]["duration"] = -3
    proc = run_cli(problem_file(tmp_path, d))
    assert proc.returncode == 2
    assert "tasks.2.duration: negative duration -3" in proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""


@pytest.mark.parametrize("content, words", [(None, "cannot read"), ("{nope", "not JSON")])
def test_unreadable_files_exit_2(tmp_path, capsys, content, words):
    f = tmp_path / "x.json"
    if content is not None:
        f.write_text(content)
    assert main(["plan", str(f)]) == 2
    assert words in capsys.readouterr().err


def test_needs_exactly_one_source(capsys):
    assert main(["plan"]) == 2
    assert "either" in capsys.readouterr().err


def test_scenario_prints_table4_beside_the_paper(capsys):
    assert main(["plan", "--scenario", "kitchen-sim1", "--method", "auction+improve"]) == 0
    out = capsys.readouterr().out
    assert "paper 208.6 s" in out and "Paper, Table 4" in out
    assert "M1+M2" in out  # the paper's handover row is shown
    rows = [line for line in out.splitlines() if "|" in line][2:-1]
    assert len(rows) == 14
    makespan = float(out.split("makespan ")[1].split(" s")[0])
    assert makespan < 208.6


def test_scenario_json_and_gantt(tmp_path, capsys):
    png = tmp_path / "k.png"
    assert main(["plan", "--scenario", "kitchen-sim2", "--json", "--gantt", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["makespan"] < 293.6
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_gantt_suffix_checked(capsys):
    assert main(["plan", "--scenario", "kitchen-sim1", "--gantt", "chart.pdf"]) == 2


@pytest.mark.parametrize("limit", ["0", "-1", "nan", "inf"])
def test_time_limit_must_be_positive(capsys, limit):
    assert main(["plan", "--scenario", "kitchen-sim1", "--time-limit", limit]) == 2
    assert "--time-limit must be > 0" in capsys.readouterr().err


def test_cut_search_is_reported_as_truncated(tmp_path, capsys):
    d = random_problem(60, 6, seed=2)
    f = problem_file(tmp_path, d)
    assert main(["plan", f, "--time-limit", "1e-9"]) == 0
    cut = json.loads(capsys.readouterr().out)
    assert cut["truncated"] is True and violations(d, cut) == []
    assert main(["plan", f]) == 0
    full = json.loads(capsys.readouterr().out)
    assert full["truncated"] is False and full["makespan"] <= cut["makespan"] + 1e-9


@pytest.mark.parametrize("content, words", [
    ("[" * 100_000, "nested too deeply"),  # json.loads raised RecursionError
    ('{"locations": {"a": [1' + "0" * 5000 + ", 0]}}", "too many digits"),  # ValueError
    ('{"locations": {"a": [0, 0]}, "robots": [{"id": "r", "capabilities": ["c"], '
     '"location": "a"}], "tasks": [{"id": "x", "capability": "c", "location": "a", '
     '"duration": 1' + "0" * 400 + "}]}", "tasks.0.duration: required: a number"),  # OverflowError
])
def test_pathological_json_exits_2_with_one_line(tmp_path, capsys, content, words):
    f = tmp_path / "x.json"
    f.write_text(content)
    assert main(["plan", str(f)]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and len(err) < 300


def test_control_characters_in_a_field_name_stay_on_one_line(tmp_path, capsys):
    d = random_problem(2, 1, seed=0)
    d["bad\nkey"] = 1
    assert main(["plan", problem_file(tmp_path, d)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad\\nkey: unknown field" in err
