"""``csv_text``: every float reads back as itself, NaN (of any float width) is an empty
cell, integers stay integers, and a list keeps its own items' text."""

import csv
import io

import numpy as np

from socp.io.report import csv_text


def _rows(text):
    return list(csv.reader(io.StringIO(text)))


def test_floats_round_trip_and_nan_is_empty():
    rng = np.random.default_rng(3)
    x = rng.normal(size=500) * 10.0 ** rng.integers(-15, 15, 500)
    x[::9] = np.nan
    rows = _rows(csv_text({"x": x, "x32": x.astype(np.float32), "i": np.arange(500), "l": [2, 2.5] * 250}))
    assert rows[0] == ["x", "x32", "i", "l"]
    for k, (a, b, i, item) in enumerate(rows[1:]):
        if np.isnan(x[k]):
            assert a == "" and b == ""
        else:
            assert float(a) == x[k] and float(b) == float(np.float32(x[k]))
        assert i == str(k) and item == ("2" if k % 2 == 0 else "2.5")


def test_a_format_applies_to_floats_and_integers():
    rows = _rows(csv_text({"x": np.array([1.23456, np.nan]), "i": np.array([3, 4])}, fmt="{:.2f}"))
    assert rows[1:] == [["1.23", "3.00"], ["", "4.00"]]
