"""The charge-sustaining series hybrid of the paper (the default bus): a diesel
engine-generator unit (EGU) and a small battery; the objective is the fuel. Its defaults
are the ``Vehicle`` dataclass's own (model/vehicle.py)."""

from __future__ import annotations

from .base import DIESEL, Powertrain, register


class SeriesHybrid(Powertrain):
    name = "series-hybrid"
    has_generator = True
    charge_sustaining = True
    fuel = DIESEL
    generator_name = "EGU"


SERIES_HYBRID = register(SeriesHybrid())
