"""The one exception bad input raises, at the edge, before any solve."""


class InputError(ValueError):
    """Bad route, vehicle or cycle data. The message names the field, row or file."""
