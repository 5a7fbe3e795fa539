"""Golden figures: the built-in line, Braunschweig and the DP line as pinned in golden.py."""

import golden

import socp
from socp.apps.filtering import filter_cycles
from socp.model import resolve_cycle


def test_builtin_line_figures(builtin_result):
    assert builtin_result.ok
    assert golden.check(builtin_result.summary(), golden.BUILTIN_LINE_10M) == []


def test_braunschweig_filter_figures():
    fr = filter_cycles([resolve_cycle("braunschweig")], socp.Vehicle(), ds=10.0)
    assert fr.result.ok and fr.filtered_report.followable
    assert golden.check(fr.summary(), golden.BRAUNSCHWEIG_10M) == []
