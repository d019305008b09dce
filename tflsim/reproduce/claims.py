"""A checkable claim of the thesis and what tflsim finds, and a reproduced figure's data."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from matplotlib.figure import Figure

from models import Vehicle
from paths import Path
from tflsim.sim.result import Result


@dataclass(frozen=True)
class Claim:
    """One row of REPRODUCTION.md.

    Attributes:
      id: stable label (``C3.1`` ...). where: section, example, equation or figure.
      thesis: what the thesis states. tflsim: what tflsim derives or measures.
      verdict: ``"reproduced"`` or ``"differs"``. evidence: the computation that shows it.
    """

    id: str
    where: str
    thesis: str
    tflsim: str
    verdict: str
    evidence: str


def check(ok: bool) -> str:
    """The verdict for a check that holds (``ok``) or not."""
    return "reproduced" if ok else "differs"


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
