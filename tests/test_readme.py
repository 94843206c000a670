"""The README's examples run as shown: every command line and the Python block, exit 0, no warning unless the text
says so (the line's comment then says WARNING).

Sizes are cut where a line would take minutes: the startup study runs a smaller study, and the DEM
lines run the small case of the tests under each case's name (cut at 60 √(d/g) but for ci.toml
itself). Everything runs in a scratch folder.
"""

import contextlib
import io
import re
import shlex
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def code_blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def command_lines():
    """The grainflow command lines of the README's shell blocks (continuations joined; the install block left out)."""
    out = []
    for block in code_blocks("sh"):
        text = block.replace("\\\n", " ")
        for line in text.splitlines():
            line = line.strip()
            if line.startswith("grainflow "):
                command, _, comment = line.partition("#")
                out.append((command.strip(), comment.strip()))
    return out


COMMANDS = command_lines()


def test_the_readme_has_its_commands():
    assert len(COMMANDS) >= 20 and all("..." not in c and "[" not in c.replace("[si]", "") for c, _ in COMMANDS)
    assert any(c.startswith("grainflow dem") for c, _ in COMMANDS)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A scratch copy of the examples, with the slow DEM cases replaced by the small one of the tests."""
    tmp = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "examples", tmp / "examples")
    ci = (ROOT / "examples/dem/ci.toml").read_text()
    for name in ("hot", "plug"):  # the small case, cut short (the run ends at t_max: the command path is the same)
        text = ci.replace('out = "dem-ci"', f'out = "dem-{name}"').replace("t_max = 300.0", "t_max = 60.0")
        (tmp / "examples/dem" / f"{name}.toml").write_text(text)
    return tmp


def _needs_lammps(command):
    from grainflow.dem.lammps_io import find_lammps
    from grainflow.errors import SolverError

    try:
        find_lammps()
    except SolverError as exc:
        pytest.skip(f"LAMMPS is not installed: {exc}")


@pytest.mark.parametrize("command, comment", COMMANDS, ids=[c[:70] for c, _ in COMMANDS])
def test_readme_command(command, comment, scratch, monkeypatch):
    from grainflow import transient_output
    from grainflow.cli import main

    monkeypatch.chdir(scratch)
    argv = shlex.split(command)[1:]
    if argv[0] == "startup":  # a smaller study: two values of each parameter
        monkeypatch.setattr(transient_output, "STUDY_VALUES", {"delta": (0.02, 0.05), "gamma": (0.1, 0.3),
                                                               "free_space": (0.1, 0.2)})
    if argv[0] == "dem":
        _needs_lammps(command)
    if argv[0] == "fit" and not (scratch / "profiles.csv").exists():
        assert main(["solve", "--gamma", "0.01", "--delta", "0.01", "--free-space", "0.1", "--wall-restitution", "0.66",
                     "--csv", "profiles.csv"]) == 0
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("error")  # a Python warning is a failure of the example
        code = main([*argv, "--no-progress"] if argv[0] in ("sweep", "map", "transient", "startup", "dem", "run")
                    else argv)
    text = out.getvalue() + err.getvalue()
    assert code == 0, text[-2000:]
    if "WARNING" in comment:
        assert "WARNING" in text  # the text explains it
    else:
        assert "WARNING" not in text and "warning" not in err.getvalue().lower(), text[-2000:]


def test_readme_python_block(tmp_path):
    (code,) = [b for b in code_blocks("python") if "import grainflow" in b]
    r = subprocess.run([sys.executable, "-W", "error", "-c", code], cwd=tmp_path, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "warning" not in r.stderr.lower() and "Traceback" not in r.stderr  # a progress bar is all it may show
