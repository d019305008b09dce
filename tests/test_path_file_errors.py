"""Bad path files: loading one gives a PathError that names the file (or a path, where the file is
in fact valid), at once; generated files (hypothesis) and the cases reported by users."""

import contextlib
import json
import math
import signal
import time
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from paths import Path, PathError, get_path

#: Wall-clock bound of one load, s: the slowest valid file here loads in well under a second.
LIMIT_S = 10.0
SETTINGS = settings(max_examples=40, deadline=timedelta(seconds=LIMIT_S), suppress_health_check=[HealthCheck.too_slow])


@contextlib.contextmanager
def bounded(seconds: float):
    """Fail, rather than hang, where the block runs longer than ``seconds`` (an interval timer's
    SIGALRM; the main thread only, as pytest runs tests)."""

    def expire(signum, frame):
        raise TimeoutError(f"loading a path file took over {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def load(file) -> Path | PathError:
    """``get_path(str(file))``: the path, or the PathError (whose message must name the file), in
    bounded time. Any other exception fails the test."""
    start = time.perf_counter()
    with bounded(2 * LIMIT_S):
        try:
            result = get_path(str(file))
        except PathError as error:
            assert file.name in str(error), str(error)
            result = error
    assert time.perf_counter() - start < LIMIT_S
    return result


def refused(file, *words: str) -> str:
    """The PathError message of loading ``file``, which must hold each of ``words``."""
    result = load(file)
    assert isinstance(result, PathError), f"{file.name} loaded: {result!r}"
    message = str(result)
    for word in words:
        assert word in message, message
    return message


def loop(n: int = 40, a: float = 100.0, b: float = 60.0) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.c_[a * np.cos(t), b * np.sin(t)]


def csv_text(points) -> str:
    return "x_m,y_m\n" + "".join(f"{x!r},{y!r}\n" for x, y in np.asarray(points, dtype=float).tolist())


def lonlat_loop(n: int = 40) -> np.ndarray:
    """A loop of about 300 m by 200 m by Toronto's waterfront, [longitude, latitude] in degrees."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.c_[-79.38 + 0.0018 * np.cos(t), 43.64 + 0.0009 * np.sin(t)]


def geojson_text(coordinates) -> str:
    feature = {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": coordinates}}
    return json.dumps({"type": "FeatureCollection", "features": [feature]})


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("path_files")


_counter = iter(range(10**9))


def write(folder, suffix: str, content: str | bytes):
    """A new file in ``folder`` holding ``content``."""
    file = folder / f"case{next(_counter)}{suffix}"
    if isinstance(content, bytes):
        file.write_bytes(content)
    else:
        file.write_text(content, encoding="utf-8")
    return file


# -- the reported cases -----------------------------------------------------------------------


def test_a_latitude_of_minus_238_is_refused_naming_the_position(folder):
    coordinates = lonlat_loop().tolist()
    coordinates[7][1] = -238.0
    message = refused(write(folder, ".geojson", geojson_text(coordinates)), "position 7", "-238.0", "latitude")
    assert "swapped" in message and "metres" in message


def test_projected_metres_in_a_geojson_are_refused_at_once(folder):
    # UTM zone 17N about Toronto: eastings ~630 km, northings ~4830 km, given as if degrees.
    utm = np.c_[630000.0, 4830000.0] + loop(200, 200.0, 120.0)
    message = refused(write(folder, ".geojson", geojson_text(utm.tolist())), "position 0", "metres", "CSV")
    assert "crosses itself" not in message


def test_swapped_axes_are_named_as_the_likely_cause(folder):
    # A loop in Sydney given [latitude, longitude]: a "latitude" of 151.2.
    sydney = np.c_[151.21, -33.87] + lonlat_loop() - lonlat_loop().mean(axis=0)
    refused(write(folder, ".geojson", geojson_text(sydney[:, ::-1].tolist())), "swapped", "[longitude, latitude]")


def test_a_binary_file_given_as_a_csv_is_named_with_the_format(folder):
    file = write(folder, ".csv", bytes(range(256)) * 4)
    message = refused(file, "not a text file", "x, y", "metres")
    assert "codec" not in message


def test_a_valid_geojson_and_csv_still_load(folder):
    path = load(write(folder, ".geojson", geojson_text(lonlat_loop().tolist())))
    assert isinstance(path, Path) and path.closed and 700.0 < path.length < 900.0
    path = load(write(folder, ".csv", csv_text(loop())))
    assert isinstance(path, Path) and path.closed


def test_a_path_far_longer_than_its_bends_are_wide_is_refused_quickly(folder):
    # Two 100 km straights 4 m apart joined by a hairpin of 2 m radius: a million search samples,
    # refused from the length and curvature before sampling or checking for crossings.
    x = 1e5 - np.geomspace(1e5, 1.0, 40)
    bend = np.linspace(-np.pi / 2, np.pi / 2, 9)[1:-1]
    hairpin = np.c_[1e5 + 1.0 + 2.0 * np.cos(bend), 2.0 + 2.0 * np.sin(bend)]
    points = np.vstack([np.c_[x, np.zeros(40)], hairpin, np.c_[x[::-1], np.full(40, 4.0)]])
    refused(write(folder, ".csv", csv_text(points)), "search samples", "units")


def test_a_loop_needing_millions_of_samples_is_refused_quickly_on_a_fresh_cache(folder, tmp_path, monkeypatch):
    # Found by the garbled-CSV property: the fit's cache entry computed the tube radius (7 million
    # search samples, 40 s) before the sample count's check could refuse the path.
    monkeypatch.setenv("TFLSIM_CACHE_DIR", str(tmp_path / "cache"))
    text = "x_m,y_m\n30000,0.0\n6.1e-15,60.0\n-100.0,7.3e-15\n-1.8e-14,-60.0\n"
    refused(write(folder, ".csv", text), "search samples", "units")


# -- generated files ----------------------------------------------------------------------------


@SETTINGS
@given(content=st.binary(max_size=2000), suffix=st.sampled_from([".csv", ".geojson", ".json"]))
def test_random_bytes_give_a_path_error(folder, content, suffix):
    result = load(write(folder, suffix, content))
    assert isinstance(result, (PathError, Path))


@st.composite
def garbled_csv(draw) -> str:
    """A valid loop's CSV, cut short and/or with characters replaced."""
    text = csv_text(loop(draw(st.integers(4, 60))))
    if draw(st.booleans()):
        text = text[: draw(st.integers(0, len(text)))]
    for _ in range(draw(st.integers(0, 6))):
        if not text:
            break
        i = draw(st.integers(0, len(text) - 1))
        text = text[:i] + draw(st.sampled_from([*"0123456789.,;-+e#x \n\t", "nan", "inf", "\u00e9"])) + text[i + 1 :]
    return text


@SETTINGS
@given(text=garbled_csv())
def test_truncated_or_garbled_csvs_give_a_path_or_a_path_error(folder, text):
    result = load(write(folder, ".csv", text))
    assert isinstance(result, (PathError, Path))


@SETTINGS
@given(n=st.integers(4, 50), value=st.sampled_from(["nan", "inf", "-inf", "1e999"]), data=st.data())
def test_non_finite_values_are_refused(folder, n, value, data):
    rows = [[repr(x), repr(y)] for x, y in loop(n).tolist()]
    rows[data.draw(st.integers(0, n - 1))][data.draw(st.integers(0, 1))] = value
    file = write(folder, ".csv", "x_m,y_m\n" + "".join(f"{x},{y}\n" for x, y in rows))
    refused(file, "not finite")


@SETTINGS
@given(n=st.integers(0, 3), suffix=st.sampled_from([".csv", ".geojson"]))
def test_too_few_points_are_refused(folder, n, suffix):
    if suffix == ".csv":
        file = write(folder, suffix, csv_text(loop(4)[:n]))
    else:
        file = write(folder, suffix, geojson_text(lonlat_loop(4)[:n].tolist()))
    refused(file)


@SETTINGS
@given(n=st.integers(6, 50), data=st.data())
def test_a_repeated_point_is_refused(folder, n, data):
    points = loop(n)
    i = data.draw(st.integers(1, n - 2))  # inside: a last point repeating the first closes the loop
    points = np.insert(points, i, points[i], axis=0)
    refused(write(folder, ".csv", csv_text(points)), "coincide")


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=30,
)


@SETTINGS
@given(coordinates=json_values)
def test_linestrings_of_wrong_types_give_a_path_or_a_path_error(folder, coordinates):
    result = load(write(folder, ".geojson", geojson_text(coordinates)))
    assert isinstance(result, (PathError, Path))


@SETTINGS
@given(
    data=st.data(),
    axis=st.integers(0, 1),
    value=st.floats(allow_nan=True, allow_infinity=True).filter(lambda v: not abs(v) <= 90.0),
)
def test_positions_out_of_range_are_refused_naming_them(folder, data, axis, value):
    coordinates = lonlat_loop().tolist()
    if axis == 0 and abs(value) <= 180.0:  # a longitude up to 180 is valid: push it beyond
        value = math.copysign(180.0 + abs(value), value)
    i = data.draw(st.integers(0, len(coordinates) - 1))
    coordinates[i][axis] = value
    refused(write(folder, ".geojson", geojson_text(coordinates)), f"position {i}")


@SETTINGS
@given(easting=st.floats(2e5, 8e5), northing=st.floats(1e5, 9.3e6), size=st.floats(50.0, 2000.0), n=st.integers(8, 200))
def test_projected_metres_are_refused_naming_the_cause(folder, easting, northing, size, n):
    points = np.c_[easting, northing] + loop(n, size, 0.6 * size)
    refused(write(folder, ".geojson", geojson_text(points.tolist())), "metres", "CSV")
