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


def test_default_job_runs_car_on_circle(capsys):
    code, out, _ = run(capsys, "run", "--json")
    assert code == 0
    summary = json.loads(out)
    assert summary["vehicle"] == "car" and summary["radius_m"] == 100.0
    assert summary["duration_s"] == pytest.approx(2 * math.pi * 100 / 50, abs=1e-3)
    # One lap: back where it started, heading advanced by 2 pi.
    final = summary["final_state"]
    assert final["x1"] == pytest.approx(0.0, abs=0.05) and final["x2"] == pytest.approx(-100.0, abs=0.05)
    assert final["x3"] == pytest.approx(2 * math.pi, abs=1e-3)
    assert summary["max_radial_error_m"] < 0.05 and summary["max_slip_mps"] < 0.05


def test_no_arguments_means_run(capsys):
    code, out, _ = run(capsys)
    assert code == 0 and "car" in out and "x4" in out


def test_list_vehicles(capsys):
    code, out, _ = run(capsys, "list", "--json")
    assert code == 0
    rows = json.loads(out)
    assert [r["name"] for r in rows] == ["unicycle", "car", "hovercraft", "trailer"]
    assert rows[1]["parameters"]["l"]["range"] == "(0, inf)"


def test_list_paths(capsys):
    code, out, _ = run(capsys, "list", "paths", "--json")
    assert code == 0
    rows = {r["name"]: r for r in json.loads(out)}
    assert rows["indy"]["options"] == {"knots": 38, "degree": 4}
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


def test_radius_too_tight_fails_with_the_fix(capsys):
    code, _, err = run(capsys, "run", "--radius", "2")
    assert code == 1 and "use radius >" in err


@pytest.mark.parametrize("where", ["missing/car.xml", "a_file/car.xml"])
def test_unwritable_output_fails_cleanly(capsys, tmp_path, where):
    (tmp_path / "a_file").write_text("not a directory")
    code, _, err = run(capsys, "model", "car", "--out", str(tmp_path / where))
    assert code == 1 and "failed" in err and err.count("\n") == 1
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
