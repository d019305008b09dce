"""A checkable claim of the thesis and what tflsim finds, and a reproduced figure's data."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from matplotlib.figure import Figure

from models import Vehicle
from paths import Path
from tflsim.reproduce.printed import PRINTED
from tflsim.sim.result import Result


@dataclass(frozen=True)
class Claim:
    """One row of REPRODUCTION.md.

    Attributes:
      id: stable label (``C3.1`` ...). where: section, example, equation or figure.
      thesis: what the thesis states. tflsim: what tflsim derives or measures.
      verdict: ``"reproduced"``, ``"differs"`` (both computed when the command runs) or ``"text"`` (a printed
        sentence no computation can check, quoted in ``thesis``). evidence: the computation that shows it.
      line: the line of the thesis text where the statement is printed (``None`` for a figure's whole content).
    """

    id: str
    where: str
    thesis: str
    tflsim: str
    verdict: str
    evidence: str
    line: int | None = None


VERDICTS = ("reproduced", "differs", "text")


def check(ok: bool) -> str:
    """The verdict for a check that holds (``ok``) or not."""
    return "reproduced" if ok else "differs"


def same(printed, derived) -> bool:
    """Whether a printed expression (or matrix) equals the derived one identically: every entry's
    difference is zero at random points and simplifies to zero (:func:`identically_zero`)."""
    import sympy as sp

    from controllers.synthesis import identically_zero

    def entries(value) -> sp.Matrix:
        return value if isinstance(value, sp.MatrixBase) else sp.Matrix([value])

    printed, derived = entries(printed), entries(derived)
    if printed.shape != derived.shape:
        return False
    for p, d in zip(printed, derived):
        difference = sp.sympify(p) - sp.sympify(d)
        if not identically_zero(difference, sorted(difference.free_symbols, key=str)):
            return False
    return True


def same_zero_set(printed, derived, *, variables) -> bool:
    """Whether a printed condition ``printed = 0`` is the derived ``derived = 0``: their ratio is a
    nonzero factor free of ``variables`` (the state and the partials of gamma)."""
    import sympy as sp

    ratio = sp.simplify(sp.sympify(derived) / sp.sympify(printed))
    return ratio != 0 and ratio.is_finite is not False and not (ratio.free_symbols & set(variables))


def symbols_by_name(*groups) -> dict[str, object]:
    """Symbols (or sympy functions) by name, for :func:`tflsim.reproduce.printed.parse`: from matrices,
    dicts (their values), sequences and single symbols."""
    import sympy as sp

    out: dict[str, object] = {}
    for group in groups:
        if isinstance(group, dict):
            values = list(group.values())
        elif isinstance(group, (sp.Symbol, sp.FunctionClass)):
            values = [group]
        else:
            values = list(group)
        out.update({str(s): s for s in values})
    return out


def printed_claim(id: str, tflsim: str, ok: bool | None, evidence: str) -> Claim:
    """The claim of a printed entry: where, line and printed text from the table; the verdict from the
    comparison ``ok`` done by the caller, or ``"text"`` for an entry with no expression (``ok`` is ``None``)."""
    entry = PRINTED[id]
    if (entry.expr is None) != (ok is None):
        raise ValueError(f"{id}: a text-only entry has no comparison, and every expression entry needs one")
    return Claim(id, entry.where, entry.text, tflsim, "text" if ok is None else check(ok), evidence, entry.line)


def claims_panel(claims: list[Claim], *, width: int = 110, fontsize: float = 7) -> Callable[[Figure], None]:
    """A figure's ``draw`` for an item with no plot: one line per claim (id, verdict, where, the start of
    what tflsim finds, ``width`` characters)."""

    def draw(figure: Figure) -> None:
        axes = figure.subplots()
        axes.axis("off")
        text = "\n".join(f"{c.id} [{c.verdict}] {c.where}: {c.tflsim[:width]}" for c in claims)
        axes.text(0.0, 1.0, text, va="top", family="monospace", fontsize=fontsize)

    return draw


@dataclass
class Reproduction:
    """What one item of ``tflsim reproduce`` computed.

    Attributes:
      name, title: the item (``--only NAME``) and the thesis figures it stands for.
      claims: its rows of REPRODUCTION.md.
      numbers: the values behind the figure (checked by the tests).
      draw: draws the figure onto a matplotlib Figure (no file I/O).
      runs: closed-loop runs to record as ``.rrd``: (label, vehicle, path, result).
    """

    name: str
    title: str
    claims: list[Claim]
    numbers: dict[str, float]
    draw: Callable[[Figure], None]
    runs: list[tuple[str, Vehicle, Path, Result]] = field(default_factory=list)
