"""Round trips, schema keeping and byte determinism of ballistic_sim.io.tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings, HealthCheck
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ballistic_sim.io.tables import TableError, read_table, write_json, write_table

FORMATS = ("parquet", "csv")


def collisions_like(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "t": rng.uniform(0, 30, n),
        "i": rng.integers(0, 10_000, n).astype(np.int64),
        "j": rng.integers(0, 10_000, n).astype(np.int64),
        "x": rng.normal(0, 300, n),
        "normal_speed": rng.exponential(20.0, n),
        "same_burst": rng.random(n) < 0.5,
    }


def assert_same_table(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert list(a) == list(b), "column order must be kept"
    for name in a:
        assert a[name].dtype == b[name].dtype, name
        assert a[name].shape == b[name].shape, name
        if a[name].dtype.kind == "f":
            # Bitwise for everything but NaN (whose payload CSV does not keep); NaN positions must match.
            nan = np.isnan(a[name])
            assert np.array_equal(nan, np.isnan(b[name])), name
            assert np.array_equal(a[name][~nan].view(np.uint64), b[name][~nan].view(np.uint64)), name
        else:
            assert np.array_equal(a[name], b[name]), name


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("n", [0, 1, 257])
def test_round_trip_keeps_values_dtypes_and_order(tmp_path: Path, fmt: str, n: int) -> None:
    table = collisions_like(n)
    path = write_table(table, tmp_path / "collisions", fmt)
    assert path == tmp_path / f"collisions.{fmt}"
    back = read_table(path)
    assert_same_table(table, back)
    assert back["same_burst"].dtype == np.bool_ and back["i"].dtype == np.int64


def test_csv_and_parquet_read_back_identical(tmp_path: Path) -> None:
    table = collisions_like(100, seed=3)
    table["x"][:4] = [np.nan, np.inf, -np.inf, -0.0]
    from_csv = read_table(write_table(table, tmp_path / "a", "csv"))
    from_parquet = read_table(write_table(table, tmp_path / "a", "parquet"))
    assert_same_table(from_parquet, from_csv)
    assert np.signbit(from_csv["x"][3])


def test_empty_table_keeps_schema(tmp_path: Path) -> None:
    empty = {k: v[:0] for k, v in collisions_like(5).items()}
    for fmt in FORMATS:
        back = read_table(write_table(empty, tmp_path / "empty", fmt))
        assert {k: v.dtype for k, v in back.items()} == {k: v.dtype for k, v in empty.items()}
        assert all(v.shape == (0,) for v in back.values())


def test_csv_format_is_documented_header_and_bools(tmp_path: Path) -> None:
    table = {"id": np.array([1, 2], dtype=np.int64), "x": np.array([0.1, 1e300]),
             "same_burst": np.array([True, False])}
    text = write_table(table, tmp_path / "t", "csv").read_text()
    assert text == "id:int64,x:float64,same_burst:bool\n1,0.1,true\n2,1e+300,false\n"


def test_plain_csv_header_is_inferred(tmp_path: Path) -> None:
    path = tmp_path / "plain.csv"
    path.write_text("id,x,flag\n1,2,true\n3,4.5,false\n")
    back = read_table(path)
    assert back["id"].dtype == np.int64 and back["x"].dtype == np.float64 and back["flag"].dtype == np.bool_
    assert back["x"].tolist() == [2.0, 4.5]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=hnp.arrays(np.float64, st.integers(0, 40), elements=st.floats(allow_nan=False, width=64)))
def test_csv_floats_round_trip_bit_for_bit(tmp_path: Path, values: np.ndarray) -> None:
    back = read_table(write_table({"v": values}, tmp_path / "h", "csv"))["v"]
    assert np.array_equal(back.view(np.uint64), values.view(np.uint64))


@pytest.mark.parametrize("fmt", FORMATS)
def test_same_table_gives_same_bytes(tmp_path: Path, fmt: str) -> None:
    table = collisions_like(500, seed=7)
    a = write_table(table, tmp_path / "one", fmt).read_bytes()
    b = write_table(table, tmp_path / "two", fmt).read_bytes()
    assert a == b


def test_parquet_metadata_has_no_timestamp(tmp_path: Path) -> None:
    path = write_table(collisions_like(10), tmp_path / "m", "parquet")
    meta = pq.read_metadata(path)
    keys = set((meta.metadata or {}).keys())
    assert keys <= {b"ARROW:schema"}, keys
    assert pq.read_schema(path).names == list(collisions_like(1))


def test_bad_tables_are_refused_with_the_column_name(tmp_path: Path) -> None:
    with pytest.raises(TableError, match="'b' has 2 rows"):
        write_table({"a": np.zeros(3), "b": np.zeros(2)}, tmp_path / "x", "csv")
    with pytest.raises(TableError, match="'s' has unsupported dtype"):
        write_table({"s": np.array(["a"])}, tmp_path / "x", "parquet")
    with pytest.raises(TableError, match="unknown table format 'xlsx'"):
        write_table({"a": np.zeros(1)}, tmp_path / "x", "xlsx")
    with pytest.raises(TableError, match="'m' must be 1-D"):
        write_table({"m": np.zeros((2, 2))}, tmp_path / "x", "csv")
    assert not list(tmp_path.iterdir()), "a refused table must leave no file"


def test_read_table_errors_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nope.csv"):
        read_table(tmp_path / "nope.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("a:int64,b:bool\n1,yes\n")
    with pytest.raises(TableError, match=r"bad.csv: column 'b'"):
        read_table(bad)
    other = tmp_path / "t.txt"
    other.write_text("a\n")
    with pytest.raises(TableError, match="unknown table suffix"):
        read_table(other)


def test_write_json_sorted_numpy_scalars(tmp_path: Path) -> None:
    path = write_json({"b": np.int64(3), "a": np.float64(0.5), "c": np.bool_(True),
                       "d": {"z": np.arange(2), "y": [np.float32(1.5)]}}, tmp_path / "s.json")
    text = path.read_text()
    assert text.endswith("\n")
    assert json.loads(text) == {"a": 0.5, "b": 3, "c": True, "d": {"y": [1.5], "z": [0, 1]}}
    assert text.index('"a"') < text.index('"b"') < text.index('"c"')
    assert '\n  "a": 0.5' in text  # indent 2


@pytest.mark.parametrize("bad", [float("nan"), np.float64("nan"), np.inf])
def test_write_json_refuses_nan_naming_the_key(tmp_path: Path, bad: float) -> None:
    with pytest.raises(ValueError, match=r"distance_p99"):
        write_json({"particles": 3, "distance_p99": bad}, tmp_path / "s.json")
    with pytest.raises(ValueError, match=r"runs\[1\]\.p50"):
        write_json({"runs": [{"p50": 1.0}, {"p50": bad}]}, tmp_path / "s.json")
    assert not (tmp_path / "s.json").exists()
