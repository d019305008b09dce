"""``tflsim reproduce``: the thesis's Chapter 3 and 4 results regenerated, with a claims-versus-measured table.

Each item computes its numbers and claims (the ``reproduce_chapter*`` modules, no I/O);
this module writes the figures (PNG), the closed-loop recordings (``.rrd``), ``REPRODUCTION.md``,
``discrepancies.md`` and ``thesis-index.md`` into the output folder, every file atomically.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path as FilePath

from matplotlib.figure import Figure

from models.parameters import suggest
from tflsim import __version__
from tflsim.atomic import atomic_output, write_text_atomic
from tflsim.reproduce.chapter3 import example_3_1_1_phase_curves, examples_3_5
from tflsim.reproduce.chapter4 import car_indy, hovercraft_ontario, trailer_sinusoid, unicycle_circle
from tflsim.reproduce.claims import VERDICTS, Claim, Reproduction
from tflsim.reproduce.constructions import constructions
from tflsim.reproduce.formulas import printed_formulas
from tflsim.reproduce.gamma_star import gamma_star
from tflsim.reproduce.index import index_report
from tflsim.reproduce.linear_case import linear_case

#: Items by name (``--only``), in the thesis's order.
ITEMS: dict[str, Callable[..., Reproduction]] = {
    "example-3.1.1": example_3_1_1_phase_curves,
    "constructions": constructions,
    "linear-case": linear_case,
    "examples-3.5": examples_3_5,
    "unicycle": unicycle_circle,
    "car": car_indy,
    "hovercraft": hovercraft_ontario,
    "trailer": trailer_sinusoid,
    "gamma-star": gamma_star,
    "formulas": printed_formulas,
}


class UnknownItemError(ValueError):
    """``--only`` named no item."""


def select(only: Sequence[str] | None) -> list[str]:
    """The item names to run; raises :class:`UnknownItemError` with suggestions."""
    names = list(only or ITEMS)
    for name in names:
        if name not in ITEMS:
            raise UnknownItemError(f"no reproduction item {name!r}{suggest(name, ITEMS)} (items: {', '.join(ITEMS)})")
    return names


def reproduce(
    out: str | os.PathLike[str],
    *,
    only: Sequence[str] | None = None,
    reduced: bool = False,
    record: bool = True,
    on_item: Callable[[str], None] | None = None,
) -> list[Reproduction]:
    """Run the items, write ``<name>.png``, ``<name>-<k>.rrd``, ``REPRODUCTION.md``, ``discrepancies.md`` and
    ``thesis-index.md`` into ``out``.

    Args:
      reduced: shorter runs and coarser grids (for tests and a first look).
      on_item: called with each item's name before it runs (progress).
    """
    from tflsim.recording.writer import write_recording

    folder = FilePath(out)
    folder.mkdir(parents=True, exist_ok=True)
    results = []
    for name in select(only):
        if on_item:
            on_item(name)
        item = ITEMS[name](reduced=reduced)
        figure = Figure(figsize=(13, 5.5) if name != "trailer" else (14, 8), layout="constrained")
        item.draw(figure)
        with atomic_output(folder / f"{name}.png") as temporary:
            figure.savefig(temporary, format="png", dpi=90)
        if record:
            for k, (label, vehicle, path, result) in enumerate(item.runs):
                properties = {
                    "item": name,
                    "run": label,
                    "vehicle": vehicle.name,
                    "path": path.name,
                    "controller": "tfl",
                    "tflsim": __version__,
                }
                write_recording(result, path, folder / f"{name}-{k}.rrd", vehicle=vehicle, properties=properties)
        results.append(item)
    source = f"tflsim {__version__}" + (", `--reduced`" if reduced else "")
    claims = [c for item in results for c in item.claims]
    write_text_atomic(folder / "REPRODUCTION.md", report(results, reduced=reduced))
    write_text_atomic(folder / "discrepancies.md", discrepancies_report(claims, source=source))
    write_text_atomic(folder / "thesis-index.md", index_report(claims, source=source))
    return results


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def counts(claims: Sequence[Claim]) -> dict[str, int]:
    """Claims by verdict: ``claims`` (all), ``reproduced``, ``differs``, ``text``."""
    return {"claims": len(claims), **{v: sum(c.verdict == v for c in claims) for v in VERDICTS}}


def _summary(claims: Sequence[Claim]) -> str:
    n = counts(claims)
    return (
        f"{n['claims']} claims: {n['reproduced']} reproduced, {n['differs']} differ (each recomputed), "
        f"{n['text']} text only (a printed sentence no computation can check)."
    )


def _where(c: Claim) -> str:
    return c.where + (f" (line {c.line})" if c.line else "")


def discrepancies_report(claims: Sequence[Claim], *, source: str) -> str:
    """docs/reproduction/discrepancies.md: every claim that differs or is text only, from the same run."""
    lines = [
        "# Where the thesis differs from what tflsim derives",
        "",
        f"Written by `tflsim reproduce` ({source}) from the claims of [REPRODUCTION.md](REPRODUCTION.md): each "
        "printed statement is parsed from its transcription (`tflsim/reproduce/printed.py`) and compared with "
        "the derivation when the command runs. Lines are those of the thesis text.",
        "",
        _summary(claims),
        "",
        "| id | where | printed | derived | evidence |",
        "|---|---|---|---|---|",
    ]
    for verdict in ("differs", "text"):
        for c in claims:
            if c.verdict == verdict:
                lines.append(
                    f"| {c.id}{' (text)' if verdict == 'text' else ''} | {_cell(_where(c))} | {_cell(c.thesis)} | "
                    f"{_cell(c.tflsim)} | {_cell(c.evidence)} |"
                )
    lines.append("")
    return "\n".join(lines)


def report(items: Sequence[Reproduction], *, reduced: bool) -> str:
    """REPRODUCTION.md: one row per claim, grouped by item, then the discrepancies."""
    claims: list[Claim] = [c for item in items for c in item.claims]
    differs = [c for c in claims if c.verdict != "reproduced"]
    lines = [
        "# Reproducing the thesis's Chapters 3 and 4",
        "",
        f"Written by `tflsim reproduce` (tflsim {__version__})" + (" with `--reduced`" if reduced else "") + ". "
        "Every value in the tflsim column is derived with the synthesis code (sympy) or measured in a "
        "closed-loop MuJoCo run here; nothing is copied from the printed formulas. A row *differs* where the "
        "printed statement does not hold as printed; the tflsim column then gives the corrected statement. "
        "A *text* row is a printed sentence no computation can check. "
        "[thesis-index.md](thesis-index.md) maps every equation and numbered statement to these rows; "
        "[discrepancies.md](discrepancies.md) lists the rows that differ.",
        "",
        _summary(claims),
        "",
    ]
    for item in items:
        lines += [
            f"## {item.title}",
            "",
            f"Figure: `{item.name}.png`"
            + (
                f"; recordings: {', '.join(f'`{item.name}-{k}.rrd`' for k in range(len(item.runs)))}"
                if item.runs
                else ""
            )
            + ".",
            "",
            "| id | where | thesis | tflsim | verdict | evidence |",
            "|---|---|---|---|---|---|",
        ]
        for c in item.claims:
            lines.append(
                f"| {c.id} | {_cell(_where(c))} | {_cell(c.thesis)} | {_cell(c.tflsim)} | **{c.verdict}** | "
                f"{_cell(c.evidence)} |"
            )
        lines.append("")
    if differs:
        lines += ["## Where the thesis differs", ""]
        lines += [f"- **{c.id}** ({_where(c)}, {c.verdict}): printed: {c.thesis}. Derived: {c.tflsim}" for c in differs]
        lines.append("")
    lines += [
        "## Parameters the thesis leaves unstated",
        "",
        "- The trailer length L: inferred as 10 m because only then is the printed x0 on Gamma* (C4.8); "
        "the speed v cancels from those conditions and stays free (5 m/s here).",
        "- The car's and hovercraft's initial conditions for Figs. 4.7 and 4.9: here 1 m off the path, 20 m "
        "from its start.",
        "",
    ]
    return "\n".join(lines)
