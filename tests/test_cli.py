"""The slosh CLI: JSON output, flags named after parameters, exit status 2 on bad input."""

import json
import subprocess
import sys

import pytest

from slosh_core.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_linear_json(capsys):
    code, out, _ = run(capsys, "linear", "--preset", "B", "--json")
    data = json.loads(out)
    assert code == 0 and round(data["nu_a"], 4) == 0.6617 and len(data["nu"]) == 5
    assert data["nu_b"] == pytest.approx(1.0384, abs=1e-4)


def test_linear_text_and_flags(capsys):
    code, out, _ = run(capsys, "linear", "--preset", "A", "--h", "3.1")
    assert code == 0 and "nu_a = 0.84278" in out


def test_simulate_json_and_csv(capsys, tmp_path):
    csv_file = tmp_path / "h.csv"
    code, out, _ = run(capsys, "simulate", "--preset", "A", "--nu-x", "0.8", "--E-ex", "0.01", "--t-end", "20",
                       "--dt", "0.1", "--q2", "0.01", "--q5", "0.001", "--csv", str(csv_file), "--json")
    assert code == 0
    tail = json.loads(out)["tail_max"]
    assert set(tail) == {"X", "q1", "q2", "q3", "q4", "q5", "eta"} and tail["q1"] > 0
    lines = csv_file.read_text().splitlines()
    assert lines[0].startswith("t,X,q1") and len(lines) == 202


def test_coefficients_json(capsys):
    code, out, _ = run(capsys, "coefficients", "--preset", "A", "--json")
    data = json.loads(out)
    assert code == 0 and "M(q) = M0" in data["conventions"]
    # nm truncation keeps 18 nonzero M1 and 8 nonzero M2 entries for the five default modes
    assert len(data["M1"]) == 18 and len(data["M2"]) == 8 and data["truncation"] == "nm"


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["linear", "--h", "-1"], "h = -1.0"),
        (["linear", "--nu-x", "nan"], "nu_x = nan"),
        (["linear", "--baffle", "--baffle-w", "2.0"], "baffle_w"),
        (["simulate", "--nu-x", "0"], "nu_x = 0.0"),
        (["simulate", "--dt", "0", "--t-end", "1"], "dt"),
        (["linear", "--zeta3", "-0.1"], "zeta3"),
    ],
)
def test_bad_value_exits_2_with_one_line(capsys, argv, fragment):
    code, out, err = run(capsys, *argv)
    assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_console_script_runs_as_subprocess():
    proc = subprocess.run([sys.executable, "-m", "slosh_core.cli", "linear", "--E-ex", "abc"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "invalid float value" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_mode_set_flag(capsys):
    code, out, _ = run(capsys, "linear", "--modes", "1,1,cos;1,1,sin;0,1,cos;2,1,cos;2,1,sin;1,2,cos", "--json")
    nu = json.loads(out)["nu"]
    assert code == 0 and len(nu) == 6 and nu[5] > nu[2]
    code, _, err = run(capsys, "linear", "--modes", "1,1,x")
    assert code == 2 and "mode" in err
