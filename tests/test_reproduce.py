"""tflsim reproduce on the reduced setting: every figure is drawn and the numbers behind it hold."""

import json

import pytest

from tflsim.cli import main
from tflsim.reproduce.items import ITEMS


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    import contextlib
    import io

    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["reproduce", "--out", str(out), "--reduced", "--json"]) == 0
    return out, json.loads(printed.getvalue())


def test_every_item_writes_its_figure_recordings_and_rows(reproduced):
    out, summary = reproduced
    assert summary["items"] == list(ITEMS)
    for name in ITEMS:
        assert (out / f"{name}.png").stat().st_size > 10_000
    assert len(list(out.glob("*.rrd"))) == 8  # unicycle 3, car 2, hovercraft 2, trailer 1
    text = (out / "REPRODUCTION.md").read_text()
    for claim in summary["claims"]:
        assert f"| {claim['id']} |" in text
        assert claim["verdict"] in ("reproduced", "differs", "text")
    counts = summary["counts"]
    assert counts["claims"] == len(summary["claims"]) == counts["reproduced"] + counts["differs"] + counts["text"]
    assert f"{counts['claims']} claims: {counts['reproduced']} reproduced, {counts['differs']} differ" in text


def test_the_discrepancies_and_the_index_come_from_the_same_claims(reproduced):
    out, summary = reproduced
    discrepancies = (out / "discrepancies.md").read_text()
    index = (out / "thesis-index.md").read_text()
    verdicts = {c["id"]: c["verdict"] for c in summary["claims"]}
    for claim, verdict in verdicts.items():
        assert (f"| {claim} |" in discrepancies or f"| {claim} (text) |" in discrepancies) == (verdict != "reproduced")
    for label in [f"({c}.{k})" for c, last in ((3, 18), (4, 21)) for k in range(1, last + 1)]:
        assert f"| {label} |" in index, label
    for statement in ("Theorem 3.1.1", "Theorem 3.1.4", "Corollary 3.3.5", "Lemma 4.3.1", "Remark 4.4.2"):
        assert f"| {statement} |" in index
    assert "| (4.13) | 1378 |" in index and "differs (F1)" in index


def test_chapter_3_numbers(reproduced):
    numbers = reproduced[1]["numbers"]
    example = numbers["example-3.1.1"]
    assert example["gamma_star_x3"] == 6.0  # printed: 2
    assert example["printed_law_alpha"] == pytest.approx(-7.0, abs=1e-6)  # -6 k2 / k1
    assert example["decay"] < 0.1  # the slowest root is -1: e^(-3) x (1 + ...) after 3 s
    assert numbers["examples-3.5"] == {"relative_degree_3.5.1": 2.0, "relative_degree_3.5.2": 3.0}


def test_chapter_4_numbers(reproduced):
    numbers = reproduced[1]["numbers"]
    assert numbers["unicycle"]["shrink"] < 0.01 and numbers["unicycle"]["final_error_max_m"] < 5e-3
    assert numbers["car"]["settled_error_max_m"] < 0.1
    assert numbers["hovercraft"]["settled_error_max_m"] < 0.1
    trailer = numbers["trailer"]
    assert trailer["x0_residual"] < 1e-7  # the printed x0 is on Gamma* with L = 10 m
    assert trailer["lglf_on_m1_max"] < 1e-11  # Fig. 4.12's bound
    assert trailer["lglf2_min"] > 1.0  # Fig. 4.14
    assert trailer["output_error_m"] < 1e-9  # Fig. 4.15
    assert trailer["well_conditioned"] == trailer["cube_points"] == 800  # Fig. 4.16: 100 per point
    assert trailer["approximate_settled_m"] < 0.05  # Remark 4.4.2
    assert numbers["formulas"] == {"unicycle_factor_is_2v": 1.0, "car_relative_degree": 3.0}


def test_verdicts_match_the_recorded_discrepancies(reproduced):
    verdicts = {c["id"]: c["verdict"] for c in reproduced[1]["claims"]}
    differ = (
        *("C3.0b", "C3.2", "C3.3"),
        *(f"F{k}" for k in (1, *range(3, 18), 19)),
        *(f"T{k}" for k in (2, 3, 4, 10, 11, 12, 13, 14, 15, 17, 18, 19)),
        *(f"V{k}" for k in (4, *range(9, 16), 19, 20)),
    )
    text = ("F18", "T6", "T7", "T22", "V21")
    for claim in differ:
        assert verdicts[claim] == "differs", claim
    for claim in text:
        assert verdicts[claim] == "text", claim
    assert sum(v == "reproduced" for v in verdicts.values()) == len(verdicts) - len(differ) - len(text)


def test_unknown_items_are_refused(capsys, tmp_path):
    assert main(["reproduce", "--out", str(tmp_path), "--only", "trailr"]) == 2
    assert "did you mean 'trailer'" in capsys.readouterr().err


def test_the_readme_and_the_committed_reproduction_give_the_commands_counts(reproduced):
    """The README's figures and docs/reproduction/ are this command's output, not hand-kept copies."""
    import pathlib
    import re

    counts = reproduced[1]["counts"]
    root = pathlib.Path(__file__).resolve().parent.parent
    expected = (
        f"{counts['claims']} claims: {counts['reproduced']} reproduced, {counts['differs']} differ (each recomputed), "
        f"{counts['text']} text only"
    )
    for name in ("REPRODUCTION.md", "discrepancies.md"):
        assert expected in (root / "docs" / "reproduction" / name).read_text(), name
    readme = (root / "README.md").read_text()
    figures = re.findall(r"(\d+) claims: (\d+) reproduced, (\d+) differ, (\d+) text only", readme)
    assert figures and set(figures) == {tuple(str(counts[k]) for k in ("claims", "reproduced", "differs", "text"))}
