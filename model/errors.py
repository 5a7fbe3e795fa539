"""The root of the package's errors and the one bad input raises, at the edge, before any
solve. They live in the lowest layer so that every layer can raise them; ``socp.errors``
gathers them with the solve-level ones."""


class SocpError(Exception):
    """Root of every error the package raises on purpose. ``option``: the Python parameter
    that gets past it (e.g. ``"stop_positions_m"``); a lower layer names no command-line
    flag, the command line adds the flag that sets it (``socp/cli/messages.py``)."""

    def __init__(self, *args, option: str | None = None):
        super().__init__(*args)
        self.option = option


class InputError(SocpError, ValueError):
    """Bad route, vehicle or cycle data, or a bad argument. The message names the field, row
    or file. A ``ValueError`` too, so an ``except ValueError`` written before it keeps working."""


class PatternError(SocpError, ValueError):
    """A solver or point cannot be moved in place to a problem of another sparsity pattern
    (or other column units, other battery window rows): build a new one. Not an
    :class:`InputError`: callers that reuse solvers catch it to assemble afresh."""


class InternalError(SocpError, AssertionError):
    """A broken invariant of the package's own assembly: a bug, never the input's fault."""


class FieldError(InputError):
    """A vehicle field whose value breaks a rule: ``"vehicle: [context: ]field rule, got
    value[; api_hint]"`` in SI field names. The reader of a vehicle file (or of
    ``socp.vehicle(...)``'s file keys) says it again in the key and unit the value was given
    in, with ``fix`` (``{key}`` stands for that key) instead of the Python API's hint."""

    def __init__(self, field: str, value, rule: str, context: str = "", api_hint: str = "", fix: str = ""):
        self.field, self.value, self.rule, self.context, self.api_hint, self.fix = field, value, rule, context, api_hint, fix
        super().__init__("vehicle: " + self.phrase(field, repr(value), api_hint))

    def phrase(self, name: str, value_text: str, hint: str = "") -> str:
        """The message without its prefix, for the field called ``name`` and the value as given."""
        head = f"{self.context}: " if self.context else ""
        return f"{head}{name} {self.rule}, got {value_text}" + (f"; {hint}" if hint else "")
