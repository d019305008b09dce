"""Derive the named paths' waypoint files from the raw geometry in ``../shared/data`` (run once).

    python paths/data/derive.py /path/to/shared/data

Writes ``indy.csv``, ``ontario_humber_bluffs.csv`` and ``ontario_credit_rouge.csv``
beside this file, in metres in the local frame of the source data (east, north,
origin 43.64 N, 79.38 W). tflsim reads only these derived files, never the raw data.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from paths.geo import lonlat_to_local

ORIGIN = (-79.38, 43.64)  # lon, lat of the source data's local frame
HERE = Path(__file__).resolve().parent


def write(name: str, points: np.ndarray, header: list[str]) -> None:
    lines = [f"# {line}" for line in header] + ["x_m,y_m"] + [f"{x:.2f},{y:.2f}" for x, y in points]
    (HERE / name).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {name}: {len(points)} points, {np.hypot(*np.diff(points, axis=0).T).sum():.0f} m polyline")


def indy(raw: Path) -> None:
    source = raw / "toronto_indy" / "toronto-indy.geojson"
    coords = np.array(json.loads(source.read_text())["features"][0]["geometry"]["coordinates"])
    assert np.array_equal(coords[0], coords[-1]), "the circuit's LineString should be closed"
    xy = lonlat_to_local(coords[:-1, 0], coords[:-1, 1], origin=ORIGIN)
    # Check the projection against the landmark table (same frame, 0.1 m rounding).
    with open(raw / "toronto_indy" / "toronto_indy_landmarks.csv", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            i = int(row["trace_index"]) % len(xy)
            error = np.hypot(xy[i, 0] - float(row["x_m"]), xy[i, 1] - float(row["y_m"]))
            assert error < 0.5, f"landmark {i} off by {error:.2f} m"
    write(
        "indy.csv",
        xy,
        [
            "Toronto street circuit at Exhibition Place (Honda Indy Toronto), closed loop, travel order of the trace.",
            "Source: open-racetrack-db ca-toronto-indy-7d40d4e5, traced from OpenStreetMap (draft geometry).",
            "(c) OpenStreetMap contributors, ODbL-1.0. Local frame: east, north (m) about 43.64 N 79.38 W.",
            "The first point is not repeated at the end.",
        ],
    )


def shoreline(raw: Path, source: str, name: str, description: str) -> None:
    with open(raw / "lake_ontario" / source, encoding="utf-8") as handle:
        rows = [r for r in csv.DictReader(line for line in handle if not line.startswith("#"))]
    xy = np.array([[float(r["x_m"]), float(r["y_m"])] for r in rows])
    write(
        name,
        xy,
        [
            description,
            f"Source: {source}: OpenStreetMap Lake Ontario polygon (relation 1206310), mainland shore,",
            "300 m morphological closing and opening, Douglas-Peucker at 25 m; west to east.",
            "(c) OpenStreetMap contributors, ODbL-1.0. Local frame: east, north (m) about 43.64 N 79.38 W.",
        ],
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("raw", type=Path, help="the shared data folder (holding toronto_indy/, lake_ontario/)")
    raw = parser.parse_args().raw
    indy(raw)
    shoreline(
        raw,
        "toronto_shore_humber_bluffs_osm_R300_dp25_enu.csv",
        "ontario_humber_bluffs.csv",
        "Lake Ontario shoreline, Humber Bay to the Scarborough Bluffs (open path, west to east).",
    )
    shoreline(
        raw,
        "toronto_shore_portcredit_rouge_osm_R300_dp25_enu.csv",
        "ontario_credit_rouge.csv",
        "Lake Ontario shoreline, Credit River mouth to Rouge River mouth (open path, west to east).",
    )


if __name__ == "__main__":
    main()
