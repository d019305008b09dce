"""tflsim bench: the matrix, failed rows that leave the others intact, interruption, reproducibility."""

import csv
import json
import os

import pytest

from controllers import register_controller
from controllers.base import Controller
from controllers.registry import CONTROLLERS
from tflsim.bench.matrix import Case, default_matrix, run_case, run_matrix
from tflsim.bench.table import comparison, format_table
from tflsim.cli import main


class Raising(Controller):
    """A law that crashes (a bug in a user's controller)."""

    name = "raising"

    def _law(self, x, t):
        raise RuntimeError("boom")


@pytest.fixture
def raising_controller():
    register_controller(Raising)
    yield "raising"
    CONTROLLERS.pop("raising")


def small(**fields):
    base = {"vehicle": "unicycle", "path": "circle:radius=2", "controller": "tfl", "duration": 2.0, "backend": "ode"}
    return Case(**{**base, **fields})


def test_default_matrix_covers_every_vehicle_path_and_applicable_controller():
    cases = default_matrix()
    combos = {(c.vehicle, c.path, c.controller) for c in cases}
    assert ("car", "indy", "stanley") in combos and ("unicycle", "circle:radius=1", "stanley") not in combos
    for vehicle in ("unicycle", "car", "hovercraft", "trailer"):
        assert len({c.path for c in cases if c.vehicle == vehicle}) == 2
    assert {c.scenario for c in cases} == {"none", "stall", "stall:measured=1"} and {c.seed for c in cases} == {0, 1, 2}
    quick = default_matrix(quick=True)
    assert len(quick) == 12 and {c.duration for c in quick} == {10.0}


def test_failed_rows_are_marked_and_the_others_are_intact(raising_controller):
    cases = [
        small(),
        small(controller=raising_controller),  # a worker that raises
        small(
            vehicle="car", path="circle:radius=100", backend="mujoco", scenario="weak-servos:factor=1e-12"
        ),  # diverges
        # Heading straight at the centre: L_g L_f alpha = 0 for alpha = |y|^2 - R^2 (a singular start).
        small(
            path="circle:radius=1",
            offset=0.5,
            heading_offset=-1.5707963267948966,
            controller_options=(("implicit", "polynomial"),),
        ),
        small(seed=1),
    ]
    run = run_matrix(cases, workers=2)
    rows = run.rows
    assert [r["status"] for r in rows] == ["ok", "failed", "failed", "failed", "ok"], [r["reason"] for r in rows]
    assert "RuntimeError: boom" in rows[1]["reason"]
    assert "diverged" in rows[2]["reason"]
    assert "singular" in rows[3]["reason"]
    assert rows[0]["metrics"]["e_max_m"] < 1e-3 and rows[4]["metrics"]["e_rms_m"] > 0
    table = comparison(rows)
    raising = next(e for e in table if e["controller"] == "raising")
    assert raising["failures"] == 1 and "boom" in format_table(table)


@pytest.mark.parametrize("workers", [1, 2])
def test_interrupting_keeps_the_finished_rows(workers):
    cases = [small(seed=k) for k in range(6)]

    def interrupt(done, total):
        if done == 2:
            raise KeyboardInterrupt

    run = run_matrix(cases, workers=workers, on_row=interrupt)
    assert run.interrupted and len(run.finished) == 2 and sum(r is None for r in run.rows) == 4


def test_the_same_matrix_gives_the_same_numbers():
    cases = [small(seed=1, scenario="noise:position=0.01"), small(seed=2, controller="pure-pursuit")]
    first = run_matrix(cases, workers=2).rows
    again = [run_case(c) for c in cases]
    for a, b in zip(first, again):
        for name, value in a["metrics"].items():
            if name != "steps_per_s":  # wall clock
                assert b["metrics"][name] == pytest.approx(value, rel=0, abs=0, nan_ok=True), name
        assert a["offset_m"] == b["offset_m"] != 0.0


def test_bench_command_writes_results_and_prints_the_table(tmp_path, capsys):
    argv = ["bench", "--vehicles", "unicycle", "--paths", "circle:radius=2", "--controllers", "tfl,tracking"]
    argv += ["--scenarios", "none", "stall:start=0.5,duration=0.5", "--seeds", "0,1", "--duration", "2"]
    argv += ["--backend", "ode", "--workers", "2", "--out", str(tmp_path), "--record"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "### unicycle on circle:radius=2" in out and "| none | tfl |" in out
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["rows"]) == 8 and not data["interrupted"]
    with open(tmp_path / "results.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 8 and {"vehicle", "controller", "scenario", "seed", "e_rms_m", "status"} <= set(rows[0])
    assert len(list(tmp_path.glob("run-*.rrd"))) == 8


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--vehicles", "bicycle"], "unknown vehicle"),
        (["--controllers", "pid"], "unknown controller"),
        (["--paths", "indyy"], "did you mean"),
        (["--scenarios", "stal"], "did you mean 'stall'"),
    ],
)
def test_bench_refuses_unknown_names_before_running(tmp_path, capsys, argv, message):
    assert main(["bench", *argv, "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err


class Dying(Controller):
    """A law whose process dies (a segfault in a user's extension, an out-of-memory kill)."""

    name = "dying"

    def _law(self, x, t):
        import os

        os._exit(3)


def test_a_dying_worker_fails_only_its_own_row():
    register_controller(Dying)
    try:
        cases = [small(seed=k) for k in range(3)] + [small(controller="dying")] + [small(seed=k) for k in range(3, 7)]
        run = run_matrix(cases, workers=2)
    finally:
        CONTROLLERS.pop("dying")
    statuses = [r["status"] for r in run.rows]
    assert statuses == ["ok"] * 3 + ["failed"] + ["ok"] * 4, [r["reason"] for r in run.rows]
    assert "worker process died" in run.rows[3]["reason"] and run.crashed


class Telling(Controller):
    """A law that fails with the value of an environment variable in its process."""

    name = "telling"

    def _law(self, x, t):
        raise RuntimeError(f"mark={os.environ.get('TFLSIM_TEST_MARK')}")


def test_workers_see_the_callers_environment_as_it_is_at_each_run(monkeypatch):
    """The fork server keeps the environment it started with; each worker is given the caller's."""
    register_controller(Telling)
    try:
        for mark in ("first", "second"):
            monkeypatch.setenv("TFLSIM_TEST_MARK", mark)
            rows = run_matrix([small(controller="telling"), small(controller="telling", seed=1)], workers=2).rows
            assert all(f"mark={mark}" in row["reason"] for row in rows), [row["reason"] for row in rows]
    finally:
        CONTROLLERS.pop("telling")


def test_a_controller_registered_inside_a_function_is_refused_for_workers_by_name():
    """Workers are new processes: a class they cannot import by name cannot reach them."""

    class Local(Raising):
        name = "local"

    register_controller(Local)
    try:
        with pytest.raises(ValueError, match=r"controller 'local' .*Local.*top level of a module.*workers=1"):
            run_matrix([small(controller="local")], workers=2)
        assert "RuntimeError: boom" in run_matrix([small(controller="local")], workers=1).rows[0]["reason"]
    finally:
        CONTROLLERS.pop("local")


def test_weak_servos_on_the_ode_backend_is_refused():
    row = run_case(small(scenario="weak-servos"))
    assert row["status"] == "failed" and "ode backend has none" in row["reason"]


def test_the_ray_executor_gives_the_local_numbers():
    pytest.importorskip("ray", reason="RAY TEST NOT RUN: pip install ray (the test extra has it)")
    cases = [small(seed=1), small(seed=2, controller="tracking"), small(seed=0, scenario="stall:start=0.5,duration=1")]
    local = run_matrix(cases, workers=2).rows
    remote = run_matrix(cases, workers=2, executor="ray").rows  # starts and stops a local Ray instance
    for a, b in zip(local, remote):
        assert (a["status"], a["reason"], a["offset_m"]) == (b["status"], b["reason"], b["offset_m"])
        for name, value in a["metrics"].items():
            if name != "steps_per_s":  # wall clock
                assert b["metrics"][name] == pytest.approx(value, rel=0, abs=0, nan_ok=True), name


def strict_loads(text):
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def bench_argv(out, *more, seeds="0,1", controllers="tfl"):
    argv = ["bench", "--vehicles", "unicycle", "--paths", "circle:radius=2", "--controllers", controllers]
    argv += ["--scenarios", "none", "--seeds", seeds, "--duration", "1", "--backend", "ode", "--workers", "1"]
    return [*argv, "--out", str(out), *more]


def test_results_json_is_strict_with_null_for_what_does_not_apply(tmp_path, capsys):
    assert main(bench_argv(tmp_path, seeds="0")) == 0
    data = strict_loads((tmp_path / "results.json").read_text())
    assert data["rows"][0]["metrics"]["lap_time_s"] is None  # 1 s on a 2 m circle: no lap
    assert data["comparison"][0]["t_converge_s"] is None  # no run started off the path


def test_an_existing_results_folder_is_refused_unless_resumed_or_overwritten(tmp_path, capsys):
    assert main(bench_argv(tmp_path)) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert main(bench_argv(tmp_path)) == 2
    err = capsys.readouterr().err
    assert "--resume" in err and "--overwrite" in err and "results.json" in err, err
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # earlier results intact


def test_resume_runs_only_the_missing_cases_and_keeps_the_earlier_rows(tmp_path, capsys):
    assert main(bench_argv(tmp_path)) == 0
    first = strict_loads((tmp_path / "results.json").read_text())["rows"]
    capsys.readouterr()
    assert main(bench_argv(tmp_path, "--resume", seeds="0,1,2")) == 0
    assert "1 runs on 1 worker(s); 2 already in" in capsys.readouterr().err
    rows = strict_loads((tmp_path / "results.json").read_text())["rows"]
    assert [r["seed"] for r in rows] == [0, 1, 2] and rows[:2] == first  # the same rows, not rerun
    with open(tmp_path / "results.csv", newline="") as handle:
        assert len(list(csv.DictReader(handle))) == 3


def test_overwrite_starts_afresh(tmp_path, capsys):
    assert main(bench_argv(tmp_path, seeds="0,1,2")) == 0
    assert main(bench_argv(tmp_path, "--overwrite", seeds="1")) == 0
    rows = strict_loads((tmp_path / "results.json").read_text())["rows"]
    assert [r["seed"] for r in rows] == [1]


class Interrupting(Controller):
    """A law whose run is interrupted (Ctrl-C in the middle of the matrix)."""

    name = "interrupting"

    def _law(self, x, t):
        raise KeyboardInterrupt


def test_an_interrupted_resume_keeps_the_earlier_and_the_finished_rows(tmp_path, capsys):
    assert main(bench_argv(tmp_path)) == 0
    first = strict_loads((tmp_path / "results.json").read_text())["rows"]
    register_controller(Interrupting)
    try:
        # tfl seed 2 runs and finishes, then the first run of "interrupting" is interrupted.
        code = main(bench_argv(tmp_path, "--resume", seeds="0,1,2", controllers="tfl,interrupting"))
    finally:
        CONTROLLERS.pop("interrupting")
    assert code == 130 and "finished rows are kept" in capsys.readouterr().err
    data = strict_loads((tmp_path / "results.json").read_text())
    assert data["interrupted"] and data["rows"][:2] == first
    assert [(r["controller"], r["seed"]) for r in data["rows"]] == [("tfl", 0), ("tfl", 1), ("tfl", 2)]
    journal = [strict_loads(line) for line in (tmp_path / "results.jsonl").read_text().splitlines()]
    assert journal == data["rows"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv", "results.json", "results.jsonl"]


def test_a_row_names_its_case_and_the_case_key_ignores_where_it_is_recorded():
    row = run_case(small())
    assert row["case"] == small().key == small(record="elsewhere.rrd").key != small(seed=1).key


def test_the_comparison_of_rows_read_back_from_results_json_is_the_same():
    from tflsim.atomic import dumps_strict, json_ready

    rows = [run_case(small(seed=1)), run_case(small(seed=2))]
    rows[0]["metrics"]["t_converge_s"] = float("nan")  # never converged: null in results.json
    read_back = strict_loads(dumps_strict(rows))
    assert json_ready(comparison(read_back)) == json_ready(comparison(rows))
