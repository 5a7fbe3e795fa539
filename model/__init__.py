"""What a vehicle, a route, a cycle and the grid are: frozen dataclasses, validation, file I/O."""

from .cycle import (
    Cycle, CycleOptions, CycleRoute, cycle_from_arrays, cycles_to_route, read_cycle, read_signals,
    read_stops, resolve_cycle,
)
from .chargers import Chargers
from .toml_keys import check_keys, did_you_mean, read_toml, unknown_key_error  # the file readers of apps use them too
from .errors import InputError
from .grid import Grid, make_grid
from .resources import bundled_cycles, bundled_lines, line_path
from .route import Route, SignalPlan, builtin_route, load_route, route_from_mapping
from .signals import Signals
from .vehicle import VEHICLE_FILE_KEYS, Vehicle, load_vehicle, vehicle, vehicle_from_mapping

__all__ = [
    "Chargers", "Cycle", "CycleOptions", "CycleRoute", "Grid", "InputError", "Route", "VEHICLE_FILE_KEYS", "Vehicle",
    "builtin_route", "bundled_cycles", "check_keys", "did_you_mean", "read_toml", "unknown_key_error", "bundled_lines", "line_path", "cycle_from_arrays", "cycles_to_route", "load_route", "load_vehicle",
    "make_grid", "read_cycle", "read_signals", "read_stops", "SignalPlan", "Signals", "resolve_cycle", "route_from_mapping", "vehicle", "vehicle_from_mapping",
]
