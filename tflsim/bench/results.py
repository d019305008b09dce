"""The benchmark's results folder: results.json, results.csv and the journal results.jsonl.

Every row goes to the journal as it finishes, so a benchmark killed at any point keeps it; a
folder's earlier rows are kept (resume) or removed (overwrite) only when asked, never lost
by default. The messages name ``tflsim bench``'s options, the folder's one user.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from tflsim.atomic import (
    JsonLines,
    check_writable,
    dumps_strict,
    read_json_lines,
    write_json_atomic,
    write_text_atomic,
)
from tflsim.bench.matrix import BenchRun, Case, run_matrix
from tflsim.bench.table import comparison

#: What a benchmark writes into its folder.
RESULTS, RESULTS_CSV, JOURNAL = "results.json", "results.csv", "results.jsonl"


class ResultsError(ValueError):
    """A results file or folder that is not what a benchmark reads or writes."""


def read_rows(path: str | Path, *, option: str) -> list[dict]:
    """The rows of a results.json (or its journal, a ``.jsonl``); ``option`` names the file in the message.

    Raises:
      ResultsError: the file cannot be read, or it is not the results of a benchmark.
    """
    path = Path(path)
    try:
        if path.suffix == ".jsonl":
            rows = read_json_lines(path)
        else:
            rows = json.loads(path.read_text(encoding="utf-8"))["rows"]
        if not all(isinstance(r, dict) and "status" in r for r in rows):
            raise ValueError("its rows are not rows of tflsim bench")
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ResultsError(f"{option} {path}: not the results of tflsim bench ({error})") from None
    return rows


@dataclass
class BenchResults:
    """A benchmark's outcome: its run, every row in the folder (earlier ones first) and their table."""

    run: BenchRun
    rows: list[dict]
    table: list[dict]


@dataclass
class ResultsFolder:
    """The folder a benchmark writes to and the rows it already holds (kept on resume).

    Open it with :meth:`open`; :meth:`pending` gives the cases still to run, :meth:`run` runs
    them and writes the results.
    """

    path: Path
    earlier: list[dict]
    resume: bool = False

    @classmethod
    def open(cls, out: str | Path, *, resume: bool = False, overwrite: bool = False) -> ResultsFolder:
        """Make ``out`` ready: its earlier rows read (``resume``), or its results and recordings
        removed (``overwrite``, which wins); a folder holding anything is refused without either.

        Raises:
          ResultsError: ``out`` is a file or cannot be made or written in, holds files and
            neither option is given, or holds results that cannot be read back.
        """
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise ResultsError(f"--out {out} is a file; give a folder for the results")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            why = (error.strerror or str(error)).lower()
            raise ResultsError(f"--out {out}: cannot make the folder ({why}); pick another --out") from None
        try:
            check_writable(out / RESULTS, option="--out")
        except ValueError as error:
            raise ResultsError(str(error)) from None
        held = sorted(p.name for p in out.iterdir())
        if overwrite:
            for name in held:
                if name in (RESULTS, RESULTS_CSV, JOURNAL) or (name.startswith("run-") and name.endswith(".rrd")):
                    (out / name).unlink()
            return cls(out, [])
        if not resume:
            if held:
                raise ResultsError(
                    f"--out {out} already holds {', '.join(held[:3])}{' ...' if len(held) > 3 else ''}: "
                    "--resume continues those results (runs not in them yet), --overwrite starts afresh, "
                    "or pick another --out"
                )
            return cls(out, [])
        rows: dict[str, dict] = {}
        unkeyed: list[dict] = []  # rows without a case key are kept, never matched
        # results.json, then the journal (a killed run's rows are only there), one row per case.
        for name in (RESULTS, JOURNAL):
            if (out / name).exists():
                for row in read_rows(out / name, option="--resume"):
                    if row.get("case") is not None:
                        rows.setdefault(row["case"], row)
                    elif name == RESULTS:
                        unkeyed.append(row)
        return cls(out, [*unkeyed, *rows.values()], resume=True)

    def pending(self, cases: Iterable[Case], *, record: bool = False) -> list[Case]:
        """The ``cases`` whose rows the folder does not hold yet; with ``record``, each writing its
        ``.rrd`` into the folder."""
        done = {row.get("case") for row in self.earlier}
        todo = [c for c in cases if c.key not in done]
        if record:
            todo = [dataclasses.replace(c, record=str(self.path / f"{c.file_stem}.rrd")) for c in todo]
        return todo

    def run(
        self,
        cases: Sequence[Case],
        *,
        workers: int = 1,
        on_row: Callable[[int, int], None] | None = None,
        executor: str = "local",
        ray_address: str | None = None,
    ) -> BenchResults:
        """Run ``cases`` (see :func:`tflsim.bench.matrix.run_matrix`), each row into the journal as it
        finishes, then write results.json and results.csv with the earlier rows and the new ones."""
        # The journal starts with the earlier rows, so it always holds every row.
        write_text_atomic(self.path / JOURNAL, "".join(dumps_strict(row) + "\n" for row in self.earlier))
        with JsonLines(self.path / JOURNAL) as journal:
            run = run_matrix(
                cases,
                workers=workers,
                on_row=on_row,
                on_result=lambda i, row: journal.append(row),
                executor=executor,
                ray_address=ray_address,
            )
        rows = [*self.earlier, *run.finished]
        table = write_results(self.path, rows, interrupted=run.interrupted, wall_s=run.wall_s)
        return BenchResults(run, rows, table)


def write_results(out: str | Path, rows: list[dict], *, interrupted: bool, wall_s: float) -> list[dict]:
    """Write results.json (strict JSON) and results.csv into ``out`` atomically; returns the comparison table."""
    out = Path(out)
    table = comparison(rows)
    write_json_atomic(out / RESULTS, {"rows": rows, "comparison": table, "interrupted": interrupted, "wall_s": wall_s})
    header, body = csv_rows(rows)
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(header)
    writer.writerows(body)
    write_text_atomic(out / RESULTS_CSV, text.getvalue())
    return table


def csv_rows(rows: Iterable[dict[str, object]]) -> tuple[list[str], list[list[object]]]:
    """(header, rows) of results.csv: every case field, status, reason, wall_s and every metric."""
    rows = list(rows)
    metric_names = sorted({name for r in rows for name in r.get("metrics", {})})
    fixed = [f.name for f in dataclasses.fields(Case) if f.name != "params"]
    extra = ["params", "is_tfl", "offset_m", "heading_offset_rad", "start_s_m", "status", "reason", "wall_s", "rrd"]
    header = [*fixed, *extra, *metric_names]
    body = []
    for r in rows:
        values = [r.get(name) for name in fixed + extra]
        values[len(fixed)] = json.dumps(r.get("params", {}), sort_keys=True)
        body.append(values + [r.get("metrics", {}).get(name) for name in metric_names])
    return header, body
