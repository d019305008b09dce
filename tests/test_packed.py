"""tflsim.kernels.packing: a compiled call whose arrays travel as one table of addresses gets the very arrays."""

import importlib.util
import inspect

import numpy as np
import pytest

from models import get_vehicle
from paths import get_path
from paths.compiled import NO_REFCOUNT, eval2, path_data
from tflsim.kernels import closed_loop, env_step
from tflsim.kernels.packing import RESERVED, arguments, check_arguments, pack, unpack_source
from tflsim.kernels.source import loop_source


def target(k, w, a, ids, mask, path, out):
    """Reads every argument and writes ``out``: a packed call must equal a direct one exactly."""
    total = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            total += a[i, j] * (i + 1) * (j + 2)
    for i in range(len(ids)):
        total += ids[i] * (2.0 if mask[i] else -1.0)
    px, py, _, _, _, _ = eval2(path, 0.3 * path.period, 0)
    out[0], out[1], out[2], out[3] = total * w + k, px, py, path.length + path.tube_radius + path.closed
    a[0, 0] = -1.0  # writes reach the caller's array
    return k + 1


KINDS = {"k": "int", "w": "float", "a": "f8_2", "ids": "i4_1", "mask": "b1_1", "path": "path", "out": "f8_1"}
ARGUMENTS = arguments(target, KINDS)


def _compiled(folder, decorator):
    """``target`` and its packed form, in a module file of their own (numba caches beside it)."""
    source = "\n".join(
        [
            "import numba\nimport numpy as np\nfrom paths.compiled import PathData, eval2",
            "from tflsim.kernels.packing import array_at\n",
            "@numba.njit\n" + inspect.getsource(target),
            unpack_source("target_packed", target, ARGUMENTS, decorator=decorator),
        ]
    )
    file = folder / "packed_probe.py"
    file.write_text(source)
    spec = importlib.util.spec_from_file_location("packed_probe", file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.target, module.target_packed


# Also without numba's reference counting, as the kernels compile: there a function may not return a
# new array, so numba.carray cannot rebuild the arrays (it failed to compile so).
@pytest.mark.parametrize(
    "decorator",
    ["@numba.njit(nogil=True, cache=True)", f"@numba.njit({', '.join(f'{k}={v!r}' for k, v in NO_REFCOUNT.items())})"],
    ids=["counted", "no reference counting"],
)
def test_a_packed_call_equals_the_direct_call(tmp_path, decorator):
    direct, packed = _compiled(tmp_path, decorator)
    rng = np.random.default_rng(0)
    values = {
        "k": 7, "w": 0.25, "a": rng.normal(size=(3, 5)), "ids": np.array([4, -2, 9], dtype=np.int32),
        "mask": np.array([True, False, True]), "path": path_data(get_path("indy")), "out": np.zeros(4),
    }  # fmt: skip
    expected_a = values["a"].copy()
    expected_out = np.zeros(4)
    assert direct(7, 0.25, expected_a, values["ids"], values["mask"], values["path"], expected_out) == 8
    table, scalars = pack(ARGUMENTS, values)
    assert packed(table) == 8 and scalars[0] == 0.25
    np.testing.assert_array_equal(values["out"], expected_out)
    np.testing.assert_array_equal(values["a"], expected_a)
    assert values["a"][0, 0] == -1.0


@pytest.mark.parametrize(
    ("name", "bad"),
    [("a", np.zeros((3, 5), dtype=np.float32)), ("a", np.zeros((5, 3)).T), ("ids", np.zeros(3, dtype=np.int64)),
     ("a", np.zeros(15))],
)  # fmt: skip
def test_pack_names_an_argument_of_the_wrong_kind(name, bad):
    values = {
        "k": 1, "w": 1.0, "a": np.zeros((3, 5)), "ids": np.zeros(3, dtype=np.int32), "mask": np.zeros(3, dtype=bool),
        "path": path_data(get_path("circle:radius=5")), "out": np.zeros(4),
    }  # fmt: skip
    values[name] = bad
    with pytest.raises(TypeError, match=f"packed argument '{name}' must be a C-contiguous"):
        pack(ARGUMENTS, values)


def _swapped(table, a, b):
    """``table`` with the names of its entries ``a`` and ``b`` exchanged (their kinds stay in place)."""
    names = [name for name, _ in table]
    i, j = names.index(a), names.index(b)
    names[i], names[j] = names[j], names[i]
    return tuple((name, kind) for name, (_, kind) in zip(names, table))


def test_an_argument_table_is_the_signatures_names_with_their_kinds():
    assert tuple(KINDS.items()) == ARGUMENTS
    assert [name for name, _ in ARGUMENTS] == list(inspect.signature(target).parameters)


@pytest.mark.parametrize(
    ("kinds", "message"),
    [
        # Two parameters of one kind swapped: the positional call would bind them to each other silently.
        ({"k": "int", "w": "float", "a": "f8_2", "ids": "i4_1", "mask": "b1_1", "out": "f8_1", "path": "path"},
         "at position 5 it has 'out' where the signature has 'path'"),
        ({"k": "int", "w": "float", "a": "f8_2", "ids": "i4_1", "mask": "b1_1", "path": "path"},
         "at position 6 it has nothing where the signature has 'out'"),
        ({**KINDS, "extra": "int"}, "at position 7 it has 'extra' where the signature has nothing"),
        ({**KINDS, "w": "f4_1"}, "parameter 'w' has unknown kind 'f4_1'"),
    ],
)  # fmt: skip
def test_an_argument_table_that_disagrees_with_its_signature_is_refused(kinds, message):
    with pytest.raises(ValueError, match=message):
        arguments(target, kinds)
    with pytest.raises(ValueError, match=message):
        unpack_source("target_packed", target, tuple(kinds.items()), decorator="@numba.njit")


@pytest.mark.parametrize(
    ("kernel", "table"),
    [(closed_loop.run, closed_loop.RUN_ARGUMENTS), (env_step.env_step, env_step.ARGUMENTS)],
    ids=["run", "env_step"],
)
def test_each_kernels_argument_table_agrees_with_its_signature(kernel, table):
    check_arguments(kernel, table)
    assert [name for name, _ in table] == list(inspect.signature(kernel).parameters)
    # The check sees two arrays of one kind swapped: the table must list the signature's order.
    with pytest.raises(ValueError, match="disagrees with its signature"):
        check_arguments(kernel, _swapped(table, "qpos", "qvel"))


@pytest.mark.parametrize("table", ["RUN_ARGUMENTS", "ARGUMENTS"])
def test_code_generation_refuses_a_kernel_table_that_disagrees_with_its_signature(table, monkeypatch):
    module = closed_loop if table == "RUN_ARGUMENTS" else env_step
    monkeypatch.setattr(module, table, _swapped(getattr(module, table), "u_path", "dist"))
    with pytest.raises(ValueError, match=r"at position \d+ it has 'dist' where the signature has 'u_path'"):
        loop_source(get_vehicle("unicycle").spec)


@pytest.mark.parametrize("name", sorted(RESERVED))
def test_a_parameter_named_as_the_packed_functions_own_names_is_refused(name):
    # The packed function binds ``table``, ``scalars`` and reads the helpers before the body runs: a
    # parameter of one of these names would take the wrong value silently.
    namespace = {}
    exec(f"def clashing(k, {name}):\n    return k\n", namespace)
    with pytest.raises(ValueError, match=f"parameter\\(s\\) \\['{name}'\\] would shadow"):
        unpack_source("clashing_packed", namespace["clashing"], (("k", "int"), (name, "f8_1")), decorator="@numba.njit")
