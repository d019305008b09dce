"""One call of a compiled function with many array arguments at the price of one argument.

numba's dispatcher checks and unboxes every argument of every call (a
:class:`paths.compiled.PathData` several times an array's work), so the call of a function of
50 arrays outweighs what a one-vehicle environment step computes. Instead, :func:`pack` writes
the arrays' addresses and shapes into one int64 table (and the float scalars into one float64
array, itself addressed by the table) once, and :func:`unpack_source` generates a compiled
function that rebuilds the arrays from the table (:func:`array_at`, no copy) and runs the
target's body on them: one argument a call.

The caller keeps the packed arrays alive and repacks after replacing any of them (a table
holds addresses, not references).

The table's slots follow the argument table's order, in :func:`pack` and in the packed function
alike; the argument table is derived from the target's signature (:func:`arguments`, which takes
only the kinds) and checked against it where the packed function is generated
(:func:`check_arguments`), so that every parameter is bound once, with a known kind, and the two
lists read in one order.
"""

from __future__ import annotations

import ast
import inspect
import textwrap
from collections.abc import Callable

import numpy as np
from numba.core import cgutils, types
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

#: numba's types of a packed table (a packed function's one argument) and of tables a row each: to
#: compile a packed function before its first call.
TABLE, TABLES = types.int64[::1], types.int64[:, ::1]
#: Array kinds: ``"<dtype>_<ndim>"``.
DTYPES = {"f8": np.float64, "i8": np.int64, "i4": np.int32, "b1": np.bool_}
#: PathData's arrays (params .. sample_xy) in its order, then its int (closed) and its floats.
_PATH_ARRAYS = ("f8_1", "f8_1", "f8_3", "f8_1", "f8_1", "f8_2", "i8_1", "i8_1", "f8_1", "f8_2")
_PATH_FLOATS = 4  # period, length, tube_radius, max_spacing
_SCALAR_KINDS = ("int", "float", "path")
#: Names a packed function binds or reads before the target's body runs: no parameter may take one.
RESERVED = frozenset({"table", "scalars", "array_at", "np", "numba", "PathData"})


def _parameters(function: Callable) -> list[str]:
    """``function``'s parameter names in order; each must be a plain positional one (a packed
    function binds each, with no defaults, keywords or ``*args``)."""
    parameters = inspect.signature(function).parameters.values()
    loose = [p.name for p in parameters if p.kind is not inspect.Parameter.POSITIONAL_OR_KEYWORD]
    if loose:
        raise ValueError(f"{function.__name__}: packed parameters must be plain positional ones, not {loose}")
    return [p.name for p in parameters]


def _check_kind(function: Callable, name: str, kind: str) -> None:
    dtype, _, ndim = kind.partition("_")
    if kind not in _SCALAR_KINDS and not (dtype in DTYPES and ndim.isdigit() and int(ndim) > 0):
        raise ValueError(f"{function.__name__}: parameter {name!r} has unknown kind {kind!r}")


def check_arguments(function: Callable, arguments: tuple[tuple[str, str], ...]) -> None:
    """Checks that ``arguments`` lists ``function``'s parameters, exactly and in its order, each
    with a known kind.

    Raises:
      ValueError: naming the first position where the table and the signature differ (or an
        unknown kind).
    """
    names, listed = _parameters(function), [name for name, _ in arguments]
    if listed != names:
        at = next((i for i, (a, b) in enumerate(zip(listed, names)) if a != b), min(len(listed), len(names)))
        table = repr(listed[at]) if at < len(listed) else "nothing"
        signature = repr(names[at]) if at < len(names) else "nothing"
        raise ValueError(
            f"the argument table of {function.__name__} disagrees with its signature: at position {at} "
            f"it has {table} where the signature has {signature}"
        )
    for name, kind in arguments:
        _check_kind(function, name, kind)


def arguments(function: Callable, kinds: dict[str, str]) -> tuple[tuple[str, str], ...]:
    """``function``'s argument table, ``(name, kind)`` per parameter in its signature's order (for
    :func:`pack` and :func:`unpack_source`): the names are the signature's, ``kinds`` gives each a
    kind (see :func:`unpack_source`) and must name the parameters in the same order.

    Raises:
      ValueError: ``kinds`` misses, adds or reorders a parameter, or holds an unknown kind.
    """
    check_arguments(function, tuple(kinds.items()))
    return tuple((name, kinds[name]) for name in _parameters(function))


@intrinsic
def array_at(typingctx, address, shape, dtype):
    """The C-contiguous array of ``dtype`` and ``shape`` (a tuple of ints) whose data is at the
    integer ``address``: a view of memory numba does not own (no copy, no reference counting), built
    in place, so that it also compiles in code without numba's reference counting, where a function
    (such as ``numba.carray``) may not return a new array."""
    if not (
        isinstance(address, types.Integer)
        and isinstance(shape, types.UniTuple)
        and isinstance(shape.dtype, types.Integer)
        and isinstance(dtype, types.NumberClass)
    ):
        return None  # numba then names the types it was given
    array_type = types.Array(dtype.instance_type, shape.count, "C")

    def codegen(context, builder, signature, args):
        array = make_array(array_type)(context, builder)
        itemsize = context.get_abi_sizeof(context.get_data_type(array_type.dtype))
        shapes = [
            context.cast(builder, extent, shape.dtype, types.intp)
            for extent in cgutils.unpack_tuple(builder, args[1], shape.count)
        ]
        size = context.get_constant(types.intp, itemsize)
        strides, stride = [], size
        for extent in reversed(shapes):  # C order: the last axis moves by one item
            strides.insert(0, stride)
            stride = builder.mul(stride, extent)
        data = builder.inttoptr(context.cast(builder, args[0], address, types.intp), array.data.type)
        populate_array(array, data=data, shape=shapes, strides=strides, itemsize=size, meminfo=None)
        return array._getvalue()

    return array_type(address, shape, dtype), codegen


def _array_source(kind: str, slot: int) -> tuple[str, int]:
    dtype, ndim = kind.split("_")
    shape = "".join(f"table[{slot + 1 + a}], " for a in range(int(ndim)))
    return f"array_at(table[{slot}], ({shape}), np.{DTYPES[dtype].__name__})", slot + 1 + int(ndim)


def unpack_source(
    name: str,
    target: Callable,
    arguments: tuple[tuple[str, str], ...],
    *,
    decorator: str,
) -> str:
    """Source of ``name(table)``: the body of ``target`` with its parameters rebuilt from :func:`pack`'s
    table (the module it goes in imports ``numba``, ``numpy as np``, :func:`array_at`, ``PathData``
    and whatever ``target``'s body names), compiled with ``decorator``.

    The body is copied, not called: a call of ``target`` would compile it as a function of its own
    and then again within the caller (LLVM optimises a callee's code once more in each caller), and
    pass each array field by field.

    Args:
      target: the function whose body runs (its template: the table is checked against its signature).
      arguments: ``target``'s parameters in order, ``(name, kind)`` (:func:`arguments`); kind ``"int"``,
        ``"float"``, ``"path"`` (a ``PathData``) or an array kind (:data:`DTYPES`, e.g. ``"f8_2"``).

    Raises:
      ValueError: ``arguments`` disagrees with ``target``'s signature (:func:`check_arguments`), or
        a parameter has a name the packed function itself uses (:data:`RESERVED`).
    """
    check_arguments(target, arguments)
    clashes = [parameter for parameter, _ in arguments if parameter in RESERVED]
    if clashes:
        raise ValueError(
            f"{target.__name__}: parameter(s) {clashes} would shadow the packed function's own names "
            f"{sorted(RESERVED)}; rename them"
        )
    slot, scalar = 2, 0  # table[0:2]: the scalars' address and count
    bindings = []
    for parameter, kind in arguments:
        if kind == "int":
            expression = f"table[{slot}]"
            slot += 1
        elif kind == "float":
            expression = f"scalars[{scalar}]"
            scalar += 1
        elif kind == "path":
            parts = [f"table[{slot}]"]
            slot += 1
            for array_kind in _PATH_ARRAYS:
                source, slot = _array_source(array_kind, slot)
                parts.append(source)
            parts += [f"table[{slot}]", *(f"scalars[{scalar + k}]" for k in range(_PATH_FLOATS))]
            slot, scalar = slot + 1, scalar + _PATH_FLOATS
            expression = f"PathData({', '.join(parts)})"
        else:
            expression, slot = _array_source(kind, slot)
        bindings.append(f"    {parameter} = {expression}\n")
    (function,) = ast.parse(textwrap.dedent(inspect.getsource(target))).body
    body = function.body
    if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0].value, "value", None), str):
        body = body[1:]  # the docstring
    statements = "".join(textwrap.indent(ast.unparse(statement), "    ") + "\n" for statement in body)
    return (
        f"{decorator}\ndef {name}(table):\n"
        f"    scalars = array_at(table[0], (table[1],), np.float64)\n"
        f"{''.join(bindings)}{statements}"
    )


def _put_array(name: str, kind: str, value: np.ndarray, table: list[int]) -> None:
    dtype, ndim = kind.split("_")
    if not (
        isinstance(value, np.ndarray)
        and value.dtype == DTYPES[dtype]
        and value.ndim == int(ndim)
        and value.flags.c_contiguous
    ):
        raise TypeError(
            f"packed argument {name!r} must be a C-contiguous {DTYPES[dtype].__name__} array of {ndim} "
            f"dimension(s), got {getattr(value, 'dtype', type(value))} {getattr(value, 'shape', '')}"
        )
    table += [value.ctypes.data, *value.shape]


def as_kind(kind: str, value) -> np.ndarray:
    """``value`` as a C-contiguous array of ``kind`` (a copy if needed: for arrays compiled code only reads)."""
    dtype, _ = kind.split("_")
    return np.ascontiguousarray(value, dtype=DTYPES[dtype])


def pack(arguments: tuple[tuple[str, str], ...], values: dict) -> tuple[np.ndarray, np.ndarray]:
    """(table, scalars) for the packed function of :func:`unpack_source` from ``values`` by name: it
    takes ``table``, which holds the address of ``scalars`` (keep both alive).

    Raises:
      TypeError: an array of another dtype, shape rank or layout than its kind.
    """
    table: list[int] = []
    scalars: list[float] = []
    for name, kind in arguments:
        value = values[name]
        if kind == "int":
            table.append(int(value))
        elif kind == "float":
            scalars.append(float(value))
        elif kind == "path":
            table.append(int(value.kind))
            for array_kind, array in zip(_PATH_ARRAYS, value[1 : 1 + len(_PATH_ARRAYS)]):
                _put_array(name, array_kind, array, table)
            table.append(int(value.closed))
            scalars += [value.period, value.length, value.tube_radius, value.max_spacing]
        else:
            _put_array(name, kind, value, table)
    floats = np.array(scalars, dtype=np.float64)
    return np.array([floats.ctypes.data, len(floats), *table], dtype=np.int64), floats
