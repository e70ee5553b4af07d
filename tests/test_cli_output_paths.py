"""Output locations that cannot be written are refused before any work (exit 2, naming the
option and why): `cassia demo --out` used to start and seed the service first and then fail
with a bare NotADirectoryError, `cassia simulate --suitability` after the whole simulation."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from clients.cli.paths import directory_problem, file_problem

ROOT = Path(__file__).resolve().parent.parent


def cassia(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "clients.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


@pytest.mark.parametrize("args, option", [
    (["demo", "--data", "f/data"], "--data"),
    (["demo", "--out", "f/out", "--data", "data"], "--out"),
    (["serve", "--data", "f/data"], "--data"),
    (["kb", "demo", "--data", "f/data"], "--data"),
    (["simulate", "--suitability", "f/maps"], "--suitability"),
    (["simulate", "--gantt", "f/g.png"], "--gantt"),
    (["plan", "--scenario", "kitchen-sim1", "--gantt", "f/g.svg"], "--gantt"),
])
def test_an_output_under_a_file_is_refused_before_any_work(tmp_path, args, option):
    (tmp_path / "f").write_text("a file, not a directory")
    done = cassia(tmp_path, *args)
    assert done.returncode == 2, (done.stdout, done.stderr)
    last = done.stderr.strip().splitlines()[-1]
    assert option in last and f"{tmp_path / 'f'} is not a directory" in last, done.stderr
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]  # nothing started or seeded
    assert not done.stdout.strip()


def test_the_checks_name_what_is_wrong(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert directory_problem(tmp_path) is None
    assert directory_problem(tmp_path / "new" / "deeper") is None  # made on the way
    assert directory_problem(afile) == "not a directory"
    assert directory_problem(afile / "x" / "y") == f"cannot be made: {afile} is not a directory"
    assert file_problem(tmp_path) == "is a directory"
    assert file_problem(afile) is None
    assert file_problem(tmp_path / "new" / "g.png") is None
    assert file_problem(afile / "g.png") == f"cannot be made: {afile} is not a directory"
