"""A non-editable install (a built wheel) ships the MJCF files and finds them."""

import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CHECK = """
import pathlib, sys
import models
from models import VEHICLES, VehiclePhysics, get_vehicle
location = pathlib.Path(models.__file__).resolve()
assert "site-packages" in location.parts, location
for name in VEHICLES:
    VehiclePhysics.build(get_vehicle(name))
import tflsim.cli, controllers, paths
for name in paths.NAMED:
    paths.get_path(name)  # the named paths' data files are in the wheel
print("ok", location)
"""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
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
    env_dir = tmp_path / "venv"
    # System site-packages supply mujoco, sympy, ...; the wheel itself goes in the venv.
    venv.EnvBuilder(system_site_packages=True, with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "--no-deps",
            "--ignore-installed",
            "-q",
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    # Run from an empty directory so the source tree cannot be imported by accident.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    result = subprocess.run([str(python), "-c", CHECK], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert str(env_dir) in result.stdout
