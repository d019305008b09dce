"""The tflsim command line: default job, listing, model export, and one-line errors."""

import json
import math

import mujoco
import pytest

from tflsim.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_default_job_is_the_car_on_indy_with_tfl(capsys):
    code, out, _ = run(capsys, "run", "--duration", "2", "--json", "--out", "")
    assert code == 0
    summary = json.loads(out)
    assert (summary["vehicle"], summary["path"], summary["controller"]) == ("car", "indy", "tfl")
    assert summary["status"] == "ok" and summary["reason"] == "duration reached"
    m = summary["metrics"]
    for key in ("e_rms_m", "e_max_m", "t_converge_s", "invariance_error_m", "max_lateral_slip_mps", "steps_per_s"):
        assert key in m
    assert m["e_max_m"] < 0.1 and m["singular_steps"] == 0


def test_run_writes_a_recording_that_reads_back(capsys, tmp_path):
    from tflsim.recording.rrd import read_recording

    out = tmp_path / "run.rrd"
    code, stdout, _ = run(
        capsys,
        "run",
        "unicycle",
        "circle:radius=5",
        "--backend",
        "ode",
        "--duration",
        "2",
        "--offset",
        "0.2",
        "--out",
        str(out),
        "--json",
    )
    assert code == 0 and json.loads(stdout)["rrd"] == str(out)
    recorded = read_recording(out)
    assert len(recorded.result.times) == 2001 and recorded.result.errors[0] == pytest.approx(0.2, abs=0.01)
    assert recorded.properties["vehicle"] == "unicycle" and recorded.properties["controller"] == "tfl"


def test_unwritable_recording_path_exits_2(capsys, tmp_path):
    code, _, err = run(capsys, "run", "--backend", "ode", "--duration", "0.2", "--out", str(tmp_path / "no" / "x.rrd"))
    assert code == 2 and "--out" in err
    assert not (tmp_path / "no").exists()


def test_options_without_a_command_mean_run(capsys):
    code, out, _ = run(capsys, "--duration", "0.5", "--backend", "ode", "--out", "")
    assert code == 0 and "car on indy with tfl (ode)" in out


def test_a_failed_run_exits_1_with_its_reason(capsys):
    code, out, _ = run(
        capsys,
        "run",
        "unicycle",
        "circle:radius=2",
        "--param",
        "u_max=0.05",
        "--offset",
        "-0.2",
        "--heading-offset",
        "-1.5",
        "--backend",
        "ode",
        "--duration",
        "60",
        "--json",
        "--out",
        "",
    )
    assert code == 1 and json.loads(out)["status"] == "failed"


def test_list_vehicles(capsys):
    code, out, _ = run(capsys, "list", "--json")
    assert code == 0
    rows = json.loads(out)
    assert [r["name"] for r in rows] == ["unicycle", "car", "hovercraft", "trailer"]
    assert rows[1]["parameters"]["l"]["range"] == "[0.001, 1e+06]"


def test_list_controllers(capsys):
    code, out, _ = run(capsys, "list", "controllers", "--json")
    assert code == 0
    rows = json.loads(out)
    assert [r["name"] for r in rows] == ["tfl", "pure-pursuit", "stanley", "lqr", "tracking", "mpc", "ppo", "sac"]
    assert [r["tfl"] for r in rows] == [True, False, False, False, False, False, False, False]
    assert [r["extra"] for r in rows] == [None, None, None, None, None, "mpc", "rl", "rl"]


def test_list_paths(capsys):
    code, out, _ = run(capsys, "list", "paths", "--json")
    assert code == 0
    rows = {r["name"]: r for r in json.loads(out)}
    assert rows["indy"]["options"] == {"knots": 38, "degree": 4, "scale": 1.0}
    assert "sine" in rows and "ontario" in rows


def test_model_export_is_loadable(capsys, tmp_path):
    target = tmp_path / "car.xml"
    code, out, _ = run(capsys, "model", "car", "--param", "l=3", "--out", str(target))
    assert code == 0 and "mujoco.viewer" in out
    model = mujoco.MjModel.from_xml_path(str(target))
    assert model.body("front_axle").pos[0] == pytest.approx(3.0)
    assert [p.name for p in tmp_path.iterdir()] == ["car.xml"]  # no temporary left


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--param", "v"], "malformed: write key=value, e.g. --param v=20"),
        (["run", "--param", "v=fast"], "'fast' is not a number"),
        (["run", "--param", "v=0"], "'v' = 0.0 is out of range"),
        (["run", "--param", "wheelbase=2"], "no parameter 'wheelbase'"),
        (["model", "carr"], "did you mean 'car'"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, message):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert message in err and err.count("\n") == 1


def test_unknown_controller_exits_2(capsys):
    code, _, err = run(capsys, "run", "--controller", "pid", "--out", "")
    assert code == 2 and "unknown controller 'pid'" in err


@pytest.mark.parametrize("where", ["missing/car.xml", "a_file/car.xml"])
def test_unwritable_output_is_refused_cleanly(capsys, tmp_path, where):
    (tmp_path / "a_file").write_text("not a directory")
    code, _, err = run(capsys, "model", "car", "--out", str(tmp_path / where))
    assert code == 2 and "--out" in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_analyze_trailer_json(capsys):
    code, out, _ = run(capsys, "analyze", "trailer", "--json")
    assert code == 0
    report = json.loads(out)
    assert report["n_star"] == 1 and report["relative_degree_uniform"] is False
    assert report["involutive"] is False and report["involutive_closure_rank"] == 4
    assert report["verdict"].startswith("unsolvable")


def test_analyze_at_a_state_reports_h_and_lglfh(capsys):
    code, out, _ = run(
        capsys,
        "analyze",
        "car",
        "circle:radius=10",
        "--param",
        "v=2",
        "--param",
        "l=3",
        "--state",
        f"10,0,{math.pi / 2},0.2",
        "--json",
    )
    assert code == 0
    report = json.loads(out)
    assert len(report["H"]) == 3 and len(report["LgLfH"]) == 3  # r = n - n* = 3
    assert report["LgLfH"][2] == pytest.approx(4.0 / 3.0 * (1 + math.tan(0.2) ** 2) * -20.0)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["analyze", "car", "indy"], "no closed-form implicit function"),
        (["analyze", "car", "--state", "1,2"], "--state needs 4 numbers"),
        (["analyze", "boat"], "unknown vehicle 'boat'"),
    ],
)
def test_analyze_bad_input(capsys, argv, message):
    code, _, err = run(capsys, *argv)
    assert code == 2 and message in err


@pytest.mark.parametrize(
    ("argv", "code_expected", "message"),
    [
        (["unicycle", "circle:radius=1", "--offset", "-1.5"], 2, "outside its tube"),
        (["unicycle", "circle:radius=1", "--state", "0.5,0,0", "--controller", "tfl"], 1, "singular"),
        (["bicycle"], 2, "unknown vehicle"),
        (["car", "indyy"], 2, "did you mean 'indy'"),
        (["car", "indy", "--controller", "pure-persuit"], 2, "did you mean 'pure-pursuit'"),
        (["car", "indy", "--param", "l=-1"], 2, "out of range"),
    ],
)
def test_runs_that_fail_leave_no_recording(capsys, tmp_path, argv, code_expected, message):
    out = tmp_path / "run.rrd"
    argv = ["run", *argv, "--backend", "ode", "--duration", "2", "--out", str(out)]
    code, stdout, err = run(capsys, *argv)
    assert code == code_expected and message in stdout + err, (stdout, err)
    if code_expected == 2:
        assert list(tmp_path.iterdir()) == []  # refused before running: nothing written
    else:  # a run that ended failed is recorded whole, under the final name only
        assert [p.name for p in tmp_path.iterdir()] == ["run.rrd"]


def test_start_at_an_arc_length(capsys):
    code, out, _ = run(capsys, "run", "unicycle", "line:length=50", "--start", "40", "--backend", "ode", "--json")
    summary = json.loads(out)
    assert code == 0 and summary["reason"] == "reached the end of the path"
    assert summary["metrics"]["progress_m"] == pytest.approx(10.0, abs=0.05)


def test_ctrl_c_during_a_run_exits_130_and_leaves_no_recording(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run.rrd"
    # The child takes SIGINT as Python does at a terminal (a background job may ignore it).
    code = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "from tflsim.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code, "run", "car", "indy", "--duration", "3600", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(5.0)  # into the run (an hour simulated takes 20 s or more)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode == 130 and "interrupted" in err
    assert list(tmp_path.iterdir()) == []  # neither the recording nor its temporary file


def strict_loads(text):
    """JSON as a strict parser reads it (Node's JSON.parse, jq): NaN and Infinity are errors."""

    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def short_recording(tmp_path_factory):
    """A recording of a 0.5 s unicycle run: no lap finished, so lap_time_s is not applicable."""
    out = tmp_path_factory.mktemp("strict") / "run.rrd"
    assert main(["run", "unicycle", "circle", "--backend", "ode", "--duration", "0.5", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "unicycle", "circle", "--backend", "ode", "--duration", "0.5", "--out", "", "--json"],
        ["play", "{rrd}", "--json"],
        ["list", "--json"],
        ["list", "paths", "--json"],
        ["list", "controllers", "--json"],
        ["analyze", "trailer", "--json"],
    ],
    ids=["run", "play", "list", "list-paths", "list-controllers", "analyze"],
)
def test_every_json_printed_is_strict_with_null_for_not_applicable(capsys, short_recording, argv):
    argv = [a.replace("{rrd}", str(short_recording)) for a in argv]
    code, out, _ = run(capsys, *argv)
    assert code == 0
    printed = strict_loads(out)
    if argv[0] in ("run", "play"):
        assert printed["metrics"]["lap_time_s"] is None  # no lap finished: not applicable


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--offset", "nan"], "--offset"),
        (["--start", "inf"], "--start"),
        (["--heading-offset=-inf"], "--heading-offset"),
        (["--gains", "nan,1"], "--gains"),
        (["--state", "0,0,nan"], "--state"),
    ],
)
def test_non_finite_numbers_are_refused_at_parse_time_naming_the_option(capsys, argv, option):
    code, _, err = run(capsys, "run", "unicycle", "circle", "--backend", "ode", "--duration", "0.2", "--out", "", *argv)
    assert code == 2 and option in err and "finite" in err, err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["unicycle", "circle", "--state", "1,2"], "initial state needs 3 numbers"),
        (["unicycle", "circle:radius=-1"], "radius must be a positive"),
        (["unicycle", "circle", "--offset", "1e6"], "outside its tube"),
        (["car", "indy", "--param", "l=1e-9"], "'l'"),
    ],
)
def test_bad_values_exit_2_like_every_usage_error(capsys, argv, message):
    code, _, err = run(capsys, "run", *argv, "--duration", "0.2", "--out", "")
    assert code == 2 and message in err and err.count("\n") == 1, err


def test_a_wheelbase_that_makes_a_degenerate_model_is_refused_with_its_range(capsys):
    code, _, err = run(capsys, "run", "car", "indy", "--param", "l=1e-9", "--duration", "0.2", "--out", "")
    assert code == 2 and "'l'" in err and "[0.001, 1e+06] m" in err and "mjMINVAL" not in err, err


def test_an_output_naming_a_directory_is_refused_before_the_run(capsys, tmp_path):
    code, out, err = run(capsys, "run", "car", "indy", "--duration", "3600", "--out", str(tmp_path))
    assert code == 2 and "--out" in err and "is a directory" in err and ".tmp" not in err, err
    assert out == "" and list(tmp_path.iterdir()) == []  # refused, not simulated for an hour


@pytest.mark.parametrize("target", ["/proc/x.rrd", "{tmp}/missing/x.rrd", "{tmp}/a_file/x.rrd"])
def test_an_unwritable_output_is_refused_naming_the_option(capsys, tmp_path, target):
    (tmp_path / "a_file").write_text("not a directory")
    target = target.replace("{tmp}", str(tmp_path))
    code, out, err = run(capsys, "run", "unicycle", "circle", "--backend", "ode", "--duration", "0.2", "--out", target)
    assert code == 2 and f"--out {target}" in err and "Errno" not in err and err.count("\n") == 1, err
    assert out == "" and sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_help_documents_the_exit_codes(capsys):
    import re

    assert main(["--help"]) == 0

    text = " ".join(capsys.readouterr().out.split())
    assert re.search(r"exit codes: 0 success .* 1 failed: .* 2 usage error.* 130 interrupted", text), text


def test_a_diverging_run_writes_no_mujoco_log_and_keeps_stdout_json(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    # v = 1e9 m/s: MuJoCo warns of a huge acceleration at the first step.
    argv = ["run", "car", "indy", "--param", "v=1e9", "--duration", "0.1", "--out", "", "--json"]
    code = "import sys; from tflsim.cli import main; sys.exit(main(sys.argv[1:]))"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}  # this checkout's tflsim
    command = [sys.executable, "-c", code, *argv]
    done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stderr
    summary = strict_loads(done.stdout)  # MuJoCo's own warning printed on stdout would break it
    assert summary["status"] == "failed" and "MuJoCo warning" in summary["reason"]
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT in the working directory


def test_run_reports_and_records_its_convergence_tolerance(tmp_path):
    """--tolerance sets t_converge_s's tolerance; the JSON reports it and tflsim play recomputes with it;
    without it, the default (1 % of the tube radius) is reported and recomputed alike."""
    import json
    import subprocess
    import sys

    from paths import get_path

    def run(*extra: str) -> tuple[dict, dict]:
        out = tmp_path / f"run{len(extra)}.rrd"
        command = [sys.executable, "-m", "tflsim.cli", "run", "unicycle", "circle:radius=5", "--duration", "1"]
        done = subprocess.run([*command, "--offset", "0.5", "--out", str(out), "--json", *extra],
                              capture_output=True, text=True, timeout=300)  # fmt: skip
        assert done.returncode == 0, done.stderr
        played = subprocess.run([sys.executable, "-m", "tflsim.cli", "play", str(out), "--json"],
                                capture_output=True, text=True, timeout=300)  # fmt: skip
        assert played.returncode == 0, played.stderr
        return json.loads(done.stdout)["metrics"], json.loads(played.stdout)["metrics"]

    given, replayed = run("--tolerance", "0.2")
    assert given["tolerance_m"] == replayed["tolerance_m"] == 0.2
    assert given["t_converge_s"] == replayed["t_converge_s"]
    default, replayed = run()
    assert (
        default["tolerance_m"]
        == replayed["tolerance_m"]
        == pytest.approx(0.01 * get_path("circle:radius=5").tube_radius)
    )


def test_specs_and_reports_describe_themselves_as_the_cli_prints_them(capsys):
    """list and analyze print what the objects say of themselves (no rows built by hand in the CLI)."""
    import json

    from controllers import CONTROLLERS
    from models import VEHICLES
    from paths import NAMED
    from tflsim.atomic import dumps_strict

    for what, expected in (
        ("vehicles", [spec.describe() for spec in VEHICLES.values()]),
        ("paths", [path.describe(name) for name, path in NAMED.items()]),
        ("controllers", [cls.describe() for cls in CONTROLLERS.values()]),
    ):
        assert main(["list", what, "--json"]) == 0
        assert json.loads(capsys.readouterr().out) == json.loads(dumps_strict(expected)), what
    car = VEHICLES["car"].describe()
    assert car["input"] == "steer_rate [rad/s]" and car["parameters"]["l"]["unit"] == "m"
    assert CONTROLLERS["tfl"].describe()["tfl"] is True and CONTROLLERS["lqr"].describe()["tfl"] is False
