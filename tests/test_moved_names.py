"""The modules' names from before tflsim's sub-packages import for one release, each with a
DeprecationWarning naming its new place, and give the new module itself."""

import subprocess
import sys

CHECK = """
import importlib, warnings
import tflsim
for old, new in tflsim.MOVED.items():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(old)
    assert module is importlib.import_module(new), old
    assert any(w.category is DeprecationWarning and new in str(w.message) for w in caught), old
for package, new, name in [
    ("tflsim.recording", "tflsim.recording.rrd", "read_recording"),
    ("tflsim.bench", "tflsim.bench.matrix", "run_matrix"),
    ("tflsim.reproduce", "tflsim.reproduce.items", "reproduce"),
]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        value = getattr(importlib.import_module(package), name)
    assert value is getattr(importlib.import_module(new), name), name
    assert any(w.category is DeprecationWarning and new in str(w.message) for w in caught), name
print(len(tflsim.MOVED))
"""


def test_every_former_module_name_still_imports_with_a_deprecation_warning():
    done = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert int(done.stdout) == 27


def test_python_dash_m_tflsim_cli_runs_the_command():
    done = subprocess.run(
        [sys.executable, "-m", "tflsim.cli", "--version"], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0 and done.stdout.startswith("tflsim "), done.stderr
