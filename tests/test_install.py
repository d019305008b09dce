"""A non-editable install (a built wheel) ships the MJCF files and finds them."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CHECK = """
import pathlib, sys
import models
from models import VEHICLES, VehiclePhysics, get_vehicle
location = pathlib.Path(models.__file__).resolve()
assert "site" in location.parts, location
for name in VEHICLES:
    VehiclePhysics.build(get_vehicle(name))
import tflsim.cli.command_line, controllers, paths
# One module of every sub-package: the wheel ships them all.
import tflsim.sim.rollout, tflsim.kernels.source, tflsim.runs.simulation, tflsim.recording.rrd
import tflsim.envs.env, tflsim.bench.matrix, tflsim.reproduce.items
for name in paths.NAMED:
    paths.get_path(name)  # the named paths' data files are in the wheel
print("ok", location)
"""


def source_copy(destination: Path) -> Path:
    """The files git tracks (or would track) copied to ``destination``: the wheel is built
    from what a clone has, not from build leftovers in the working tree."""
    listing = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    for name in listing:
        if (ROOT / name).is_file():
            target = destination / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, target)
    return destination


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    source = source_copy(tmp_path_factory.mktemp("source"))
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(source)],
        check=True,
        capture_output=True,
    )
    (found,) = out.glob("tflsim-*.whl")
    return found


def test_wheel_contains_models_and_packages(wheel):
    import zipfile

    names = zipfile.ZipFile(wheel).namelist()
    for vehicle in ("unicycle", "car", "hovercraft", "trailer"):
        assert f"models/{vehicle}.xml" in names
    for package in ("tflsim", "models", "controllers", "paths"):
        assert f"{package}/__init__.py" in names
    for data in ("indy.csv", "ontario_humber_bluffs.csv", "ontario_credit_rouge.csv", "README.md"):
        assert f"paths/data/{data}" in names
    assert not any(name.startswith("tests/") for name in names)


def test_installed_wheel_loads_every_model(wheel, tmp_path):
    target = tmp_path / "site"
    # The wheel alone into its own directory; its dependencies come from this environment.
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
    )
    # Run from an empty directory so the source tree cannot be imported by accident.
    env = {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, "PYTHONPATH": str(target)}
    result = subprocess.run([sys.executable, "-c", CHECK], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert str(target) in result.stdout
