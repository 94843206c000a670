"""Bad data files and options give one line naming the file (and the row and column), exit 2: never a traceback.

The property test writes random and adversarial bytes, text and CSV to a file and runs both entry points, the API
reader and `grainflow fit` in-process: the outcome is a result, or an InputError / one line on stderr with exit 2.
"""

import contextlib
import io
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grainflow import InputError
from grainflow.cli import main
from grainflow.fitting import ProfileData, read_profiles

START = ["--gamma", "0.1", "--delta", "0.02", "--free-space", "0.1", "--wall-restitution", "0.7"]


def run(*args):
    """grainflow in-process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in args])
    return rc, out.getvalue(), err.getvalue()


BAD = {  # name -> (content, what the one line must say)
    "garbage text": ("hello world\nfoo bar\n", "line 1 (header), column 1 must be a column name"),
    "empty": ("", "must be a CSV file with a header line and data rows; got 'an empty file'"),
    "comments only": ("# nothing\n\n# here\n", "got 'only comments and blank lines'"),
    "binary": (bytes(range(256)) * 3, "must be a text (CSV) file or the NetCDF file of grainflow transient"),
    "not utf-8": (b"y,flow_velocity\n0.1,\xff\xfe\n", "bytes that are not UTF-8 text"),
    "non-numeric cell": ("y,flow_velocity\n0.1,1\n0.2,2\n0.3,abc\n", "row 3 (line 4), column flow_velocity must be "
                                                                     "a finite number; got 'abc'"),
    "empty cell": ("y,flow_velocity\n0.1,\n", "row 1 (line 2), column flow_velocity must be a finite number; got ''"),
    "nan cell": ("y,flow_velocity\n0.1,1\n0.2,NaN\n", "row 2 (line 3), column flow_velocity must be a finite number"),
    "inf cell": ("# made by hand\ny,flow_velocity\n0.1,inf\n", "row 1 (line 3), column flow_velocity must be a finite"),
    "overflowing cell": ("y,flow_velocity\n0.1,1e999\n", "column flow_velocity must be a finite number; got '1e999'"),
    "y above 1": ("y,flow_velocity\n0.5,1\n1.5,1\n", "row 2 (line 3), column y must be in [0, 1] (y/h); got 1.5"),
    "y below 0": ("y,flow_velocity\n-0.1,1\n0.5,1\n", "row 1 (line 2), column y must be in [0, 1]"),
    "duplicate column": ("y,flow_velocity,flow_velocity\n0.1,1,2\n", "a header with each column once"),
    "duplicate with unit": ("y,y [mm],flow_velocity\n0.1,1,2\n", "y is column 1 and column 2"),
    "missing y": ("flow_velocity\n1\n", "a header with a column y"),
    "no observable": ("y\n0.5\n", "columns must be at least one of flow_velocity"),
    "unknown column": ("y,velocity\n0.1,1\n", "got 'velocity' (unknown column)"),
    "errors without values": ("y,flow_velocity_err\n0.1,1\n", "a column flow_velocity beside flow_velocity_err"),
    "negative error bar": ("y,flow_velocity,flow_velocity_err\n0.1,1,0.1\n0.2,1,-0.1\n",
                           "row 2 (line 3), column flow_velocity_err must be a positive number (a standard error)"),
    "zero error bar": ("y,flow_velocity,flow_velocity_err\n0.1,1,0\n", "column flow_velocity_err must be a positive"),
    "short row": ("y,flow_velocity\n0.1,1\n0.2\n", "row 2 (line 3) must be 2 values like the header"),
    "semicolons": ("y;flow_velocity\n0.1;1\n", "(columns are separated by commas)"),
    "bad quoting": ('y,"flow_velocity\n0.1,1\n', "line 1 must be a line of comma-separated values"),
    "unknown unit": ("y [blorps],flow_velocity\n0.1,1\n", "not a unit pint knows"),
    "unit of the wrong kind": ("y [kg],flow_velocity\n0.1,1\n", "column y [kg] must be in a unit of [length]"),
    "solid fraction in percent unflagged": ("y,solid_fraction\n0.1,47\n0.5,50\n",
                                            "column solid_fraction must be in [0, 1] (a volume fraction"),
    "mixed error bars": ("y,flow_velocity,granular_temperature,granular_temperature_err\n0.1,1,1,1\n0.5,1,1,1\n",
                         "error bars must be given for every fitted observable or for none"),
    "recorded twice": ("# parameter q = 1\n# parameter q = 2\ny,flow_velocity\n0.1,1\n", "line 2 must be a "
                                                                                        "parameter recorded once"),
}


@pytest.mark.parametrize("label", list(BAD))
def test_bad_file_gives_one_line_naming_it(tmp_path, label):
    content, expected = BAD[label]
    path = tmp_path / "profiles.csv"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    rc, out, err = run("fit", path, "--fit", "q", *START)
    assert rc == 2 and out == "", (label, out, err)
    assert err.count("\n") == 1 and err.startswith(f"grainflow fit: error: {path}"), (label, err)
    assert expected in err, (label, err)
    with pytest.raises(InputError) as exc:  # the API says the same
        ProfileData.from_file(path)
    assert "\n" not in str(exc.value)


def test_bad_recorded_parameter_names_the_file_and_line(tmp_path):
    path = tmp_path / "solve.csv"
    assert run("solve", *START, "--csv", path)[0] == 0
    path.write_text(path.read_text().replace("# parameter delta = 0.02", "# parameter delta = 2"))
    rc, out, err = run("fit", path, "--fit", "q")
    assert rc == 2 and err.count("\n") == 1
    assert f"{path}, line 3, recorded parameter delta must be a real number in" in err and "got 2" in err
    assert run("fit", path, "--fit", "q", "--delta", "0.02")[0] == 0  # the flag overrides the bad record
    # a frictionless wall (a transient run may have one) has no steady state to fit
    path.write_text(path.read_text().replace("# parameter slip_length = 0.0", "# parameter slip_length = inf")
                    .replace("# parameter slip_length_right = 0.0", "# parameter slip_length_right = inf"))
    rc, out, err = run("fit", path, "--fit", "q", "--delta", "0.02")
    assert rc == 2 and err.count("\n") == 1
    assert f"{path}, line 10, recorded parameter slip_length must be finite for a fit" in err


@pytest.mark.parametrize("args, expected", [
    (["--plot", "out.xyz"], "--plot: plot must be a file name ending in .png, .pdf, .svg; got 'out.xyz'"),
    (["--plot", "/no/such/folder/fit.png"], "--plot: plot must be a file in an existing folder"),
    (["--time", "3"], "--time: time must be given only for a NetCDF file"),
    (["--units", "y"], "--units: units must be NAME=UNIT"),
    (["--units", "speed=m/s"], "--units: units must be NAME=UNIT with NAME among y, flow_velocity"),
    (["--y-unit", "mm", "--units", "y=m"], "--y-unit: y_unit must be the unit of y given once"),
    (["--observables", "solid_fraction"], "--observables: observables must be columns of"),
    (["--fit", "q,delta"], "--fit must be names among t, q, r"),
    (["--fit", "q,q"], "--fit must be each constant once"),
])
def test_bad_options_are_refused_before_any_work(tmp_path, args, expected):
    path = tmp_path / "d.csv"
    path.write_text("y,flow_velocity\n0.1,1\n0.5,1.2\n0.9,1\n")
    argv = ["fit", path, *START, *args] + (["--fit", "q"] if "--fit" not in args else [])
    rc, out, err = run(*argv)
    assert rc == 2 and out == "" and err.count("\n") == 1, err
    assert expected in err, err
    assert not list(tmp_path.glob("*.png"))


def test_a_missing_file_or_a_folder(tmp_path):
    for path, expected in ((tmp_path / "none.csv", "must be an existing file"), (tmp_path, "must be a file")):
        rc, out, err = run("fit", path, "--fit", "q", *START)
        assert rc == 2 and err.count("\n") == 1 and expected in err


def test_a_damaged_netcdf_file(tmp_path):
    path = tmp_path / "transient.nc"
    path.write_bytes(b"CDF\x01" + bytes(range(200)))
    rc, out, err = run("fit", path, "--fit", "q", *START)
    assert rc == 2 and err.count("\n") == 1 and "must be a NetCDF-3 file of grainflow transient" in err


# ---- the property test ------------------------------------------------------------------------
HEADERS = ["y", "y [mm]", "y [m]", "y [kg]", "flow_velocity", "flow_velocity [m/s]", "flow_velocity_err",
           "granular_temperature", "granular_temperature_err", "thermal_velocity", "solid_fraction",
           "solid_fraction [%]", "gap", "gap_over_diameter", "velocity", "", " ", "y [", "#y", '"y"']
CELLS = ["0", "0.5", "1", "-1", "1e-320", "1e308", "1e999", "nan", "inf", "-inf", "abc", "", " ", '"', "0x10",
         "1_0", "１", "0.25", "3", "-0.0", "1e-300", "2e-5"]


def _csv_text(draw_header, draw_rows):
    return ",".join(draw_header) + "\n" + "\n".join(",".join(r) for r in draw_rows) + "\n"


contents = st.one_of(
    st.binary(max_size=300),
    st.text(max_size=300),
    st.builds(_csv_text, st.lists(st.sampled_from(HEADERS), min_size=1, max_size=5),
              st.lists(st.lists(st.sampled_from(CELLS), min_size=0, max_size=6), max_size=6)),
    # well-formed files with arbitrary numbers (some of which the fit must then cope with)
    st.builds(lambda ys, us, pre: pre + "y,flow_velocity\n" + "".join(f"{y!r},{u!r}\n" for y, u in zip(ys, us)),
              st.lists(st.one_of(st.floats(-0.5, 1.5), st.floats()), min_size=0, max_size=8),
              st.lists(st.one_of(st.floats(-1e3, 1e3), st.floats()), min_size=0, max_size=8),
              st.sampled_from(["", "# parameter q = 1\n", "# parameter gamma = x\n", "# model\n", "\ufeff"])),
)


@settings(max_examples=80, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(content=contents)
def test_any_file_gives_a_result_or_one_line(content):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "profiles.csv"
        path.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8", "surrogatepass"))
        try:
            data = read_profiles(path).data()
        except InputError as exc:
            assert "\n" not in str(exc)
        else:
            assert isinstance(data, ProfileData) and np.all((data.y >= 0) & (data.y <= 1))
            assert all(np.all(np.isfinite(v)) for v in data.values.values())
        rc, out, err = run("fit", path, "--fit", "q", *START)
        assert rc in (0, 2), err
        assert "Traceback" not in err + out
        if rc == 2:
            assert out == "" and err.count("\n") == 1 and err.startswith("grainflow fit: error: ")
        else:
            assert err == "" and "nan" not in out.lower() and "reduced chi2" in out


def test_data_far_from_the_model_scale(tmp_path):
    """Data far from the model's scale: a limit, a refusal naming what the data cannot determine, or (1e100 away)
    a refusal of the data; one line each time, never NaN."""
    path = tmp_path / "d.csv"
    for scale, expected in ((1e-20, ">= 1000   (at the upper bound of the fit"),  # U ~ q^(-3/4) wants q -> inf
                            (1e20, "data do not constrain q*s"),  # at 1e20 the model's U is lost in rounding
                            (1e-100, "within 1e-30..1e30"), (1e100, "within 1e-30..1e30"),
                            (5e-324, "within 1e-30..1e30")):
        path.write_text("y,flow_velocity\n" + "".join(f"{y},{scale * math.sin(math.pi * y)!r}\n"
                                                      for y in (0.1, 0.3, 0.5, 0.7)))
        rc, out, err = run("fit", path, "--fit", "q", *START)
        assert "nan" not in out.lower() and expected in out + err, (scale, out, err)
        assert rc == 0 if ">=" in expected else (rc == 2 and err.count("\n") == 1), (scale, err)
