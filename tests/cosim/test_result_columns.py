"""A run's columns as arrays: the same values as its DataFrame, and the reductions the
metrics use give pandas' answers bit for bit (a campaign record must not depend on
whether its metrics read the frame or the arrays)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from orchestrator.cosim.results import RunResult, skipna_max, skipna_mean, skipna_min


def _result() -> RunResult:
    rng = np.random.default_rng(7)
    times = np.arange(6) * 0.1
    values = rng.normal(size=(6, 2))
    values[2, 1] = math.nan
    other = [[k, k % 2 == 0, f"s{k}"] for k in range(6)]
    return RunResult.build(
        times=times,
        values=values,
        names=["a.x", "a.y"],
        other=other,
        other_names=["b.count", "b.flag", "b.label"],
        units={"a.x": "m", "a.y": "m/s"},
        types={"b.count": "Integer", "b.flag": "Boolean", "b.label": "String"},
        status="completed",
        reason="",
        end_time=0.5,
        end_values={},
    )


def test_every_column_equals_the_frames_column_bit_for_bit() -> None:
    result = _result()
    frame = result.data
    assert list(result.columns) == list(frame.columns)
    for name in frame.columns:
        expected = frame[name].to_numpy()
        got = result.columns[name]
        assert got.dtype.kind == expected.dtype.kind or got.dtype == object, name
        assert [repr(v) for v in got.tolist()] == [repr(v) for v in expected.tolist()], name
    assert frame.attrs["units"] == {
        "time": "s",
        "a.x": "m",
        "a.y": "m/s",
        "b.count": "",
        "b.flag": "",
        "b.label": "",
    }
    assert result.summary()["types"]["b.flag"] == "Boolean" and result.rows == 6
    assert "b.label" in result.columns and "c.z" not in result.columns
    with pytest.raises(KeyError):
        result.columns["c.z"]


def test_a_result_read_back_gives_its_frame_and_columns() -> None:
    frame = _result().data
    again = RunResult(data=frame, status="completed")
    assert again.data is frame
    assert np.array_equal(again.columns["a.x"], frame["a.x"].to_numpy())
    with pytest.raises(ValueError, match="either data or columns"):
        RunResult(status="completed")


@pytest.mark.parametrize(
    "values",
    [
        np.random.default_rng(1).normal(size=4001),
        np.where(np.arange(1001) % 7 == 0, math.nan, np.random.default_rng(2).normal(size=1001)),
        np.full(5, math.nan),
        np.array([], dtype=float),
        np.array([True, False, True, True]),
        np.array([3, -1, 4], dtype=np.int64),
    ],
    ids=["plain", "with-nan", "all-nan", "empty", "bool", "int"],
)
def test_the_reductions_are_pandas_series_reductions_bit_for_bit(values: np.ndarray) -> None:
    series = pd.Series(values)
    for ours, theirs in (
        (skipna_min, series.min),
        (skipna_max, series.max),
        (skipna_mean, series.mean),
    ):
        expected = float(theirs())
        got = ours(values)
        assert (math.isnan(got) and math.isnan(expected)) or got == expected, ours.__name__
