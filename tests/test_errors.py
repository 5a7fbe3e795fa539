"""One error root: every error the package raises on purpose is a ``SocpError``, and the
subclasses keep the built-in bases that callers caught before (``except ValueError``)."""

import ast
import builtins
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA

import socp
from socp import errors
from socp.assemble import build_scp_problem
from socp.assemble.csc import csc_from_triplets
from socp.core.conic import ConicSolver, make_settings
from socp.core.reference import initial_reference
from socp.core.scp import ScpSolver
from socp.io.cbf import read_cbf

SOURCES = [Path(socp.__file__).parent, Path(socp.model.__file__).parent, Path(socp.assemble.__file__).parent]
BUILTIN_ERRORS = {name for name, value in vars(builtins).items()
                  if isinstance(value, type) and issubclass(value, BaseException)}
# (file, function, exception) raised on purpose that are not SocpErrors, and why
ALLOWED_BARE = {
    ("export.py", "_json_default", "TypeError"),  # json.dumps's protocol for a type it cannot write
    ("report.py", "_json_default", "TypeError"),  # the same
    ("feed.py", "parse_time_s", "ValueError"),  # caught two lines below and said as an InputError
    ("__init__.py", "<module>", "ImportError"),  # socp/__init__.py: a source checkout is not the package
    ("__init__.py", "__getattr__", "AttributeError"),  # the module protocol of a missing name
    ("sweep.py", "_terminate", "KeyboardInterrupt"),  # a signal handler turning SIGTERM into Ctrl-C's path
}


def test_input_error_is_a_socp_error_and_a_value_error():
    assert issubclass(socp.InputError, socp.SocpError)
    assert issubclass(socp.InputError, ValueError)
    assert socp.InputError is errors.InputError is socp.model.InputError


def test_every_public_error_derives_from_the_root():
    for name in errors.__all__:
        assert issubclass(getattr(errors, name), errors.SocpError), name


def _bare_raises():
    """(file, function, exception) of every ``raise <built-in exception>`` in the package."""
    found = []
    for root in SOURCES:
        for path in sorted(root.rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            scopes = [(node, node.name) for node in ast.walk(tree)
                      if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]
            owner = {}
            for scope, name in scopes:  # innermost function wins: nested ones come later in the walk
                for node in ast.walk(scope):
                    owner[id(node)] = name
            for node in ast.walk(tree):
                if not isinstance(node, ast.Raise) or node.exc is None:
                    continue
                target = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                if isinstance(target, ast.Name) and target.id in BUILTIN_ERRORS:
                    found.append((path.name, owner.get(id(node), "<module>"), target.id, f"{path}:{node.lineno}"))
    return found


def test_no_bare_builtin_raise_outside_the_named_exceptions():
    found = _bare_raises()
    assert found, "the walk found no raise at all: it is not reading the package"
    stray = [where for file, function, exc, where in found if (file, function, exc) not in ALLOWED_BARE]
    assert not stray, f"raise a SocpError subclass (socp.errors) instead: {stray}"
    unused = ALLOWED_BARE - {(file, function, exc) for file, function, exc, _ in found}
    assert not unused, f"allowed but no longer raised (drop them from ALLOWED_BARE): {unused}"


@pytest.fixture(scope="module")
def solver(short_grid, vehicle):
    return ScpSolver(short_grid, vehicle)


@pytest.mark.parametrize("kwargs, words", [({"eps_mps": 0.0}, "eps must be > 0"),
                                           ({"max_iterations": 0}, "max_iterations must be >= 1")])
def test_scp_arguments_are_input_errors(solver, kwargs, words):
    with pytest.raises(socp.InputError, match=words):
        solver.run(**kwargs)


def test_reference_of_the_wrong_length_is_an_input_error(solver):
    with pytest.raises(socp.InputError, match="one value per node"):
        solver.set_reference(np.ones(3))


def test_unknown_clarabel_setting_is_an_input_error():
    with pytest.raises(socp.InputError, match="unknown Clarabel setting 'no_such_setting'"):
        make_settings(no_such_setting=1)


def test_another_pattern_is_a_pattern_error_not_bad_input(short_route, short_grid, vehicle):
    v = initial_reference(short_grid, vehicle)
    solver = ConicSolver(build_scp_problem(short_grid, vehicle, v))
    coarse = socp.make_grid(short_route, 20.0)
    other = build_scp_problem(coarse, vehicle, initial_reference(coarse, vehicle))
    with pytest.raises(errors.PatternError, match="sparsity pattern differs") as caught:
        solver.replace(other)
    assert isinstance(caught.value, ValueError) and not isinstance(caught.value, socp.InputError)


def test_a_released_solver_says_so(short_grid, vehicle):
    solver = ScpSolver(short_grid, vehicle)
    solver.run(release=True)
    with pytest.raises(errors.ReleasedError, match="released") as caught:
        solver.solve_convex()
    assert isinstance(caught.value, RuntimeError) and isinstance(caught.value, socp.SocpError)


def test_a_duplicate_matrix_entry_is_an_internal_error():
    rows, cols = np.array([0, 0]), np.array([1, 1])
    with pytest.raises(errors.InternalError, match=r"duplicate matrix entry at \(0, 1\)"):
        csc_from_triplets(rows, cols, np.ones(2), (2, 2))


def test_a_bad_cbf_file_names_itself(tmp_path):
    path = tmp_path / "bad.cbf"
    path.write_text("VER\n4\n")
    with pytest.raises(socp.InputError, match=r"bad\.cbf: CBF version above 3"):
        read_cbf(path)


def test_dp_grid_sizes_are_input_errors():
    from socp.apps.dp import solve_dp

    route = socp.load_route(DATA / "dp_line.toml")
    with pytest.raises(socp.InputError, match="n_speed must be >= 3"):
        solve_dp(route, ds=25.0, n_speed=2)
