"""Component sizing by optimisation: the battery and generator sizes within bounds that
minimise the total cost per 100 km over one or several routes.

The problem, in the scales ``x`` (``battery_scale``, ``generator_scale``; 1 = the base
vehicle's component) within ``[lower, upper]``::

    min_x  sum_r w_r E_r(x) / L_r x 100  +  sum_c price_c x size_c(x) x annuity / (years x km) x 100

``E_r(x)`` is the energy cost of route ``r`` (length ``L_r``) driven by the fuel-optimal
profile and power split of the vehicle at ``x``: one full solve, exactly verified. The
sizes enter that solve through power limits times speed and through mass, not convexly,
so the outer problem is searched with the gradient from the solve's sensitivities (the
derivative of the SCP's fixed point, ``core/sensitivity.py``; mass change included) at the
sizing's prices: two sizes by a projected descent whose step goes to the optimum of each
size's model of its energy saving, a power of its scale (:mod:`.descent`), one size by
cutting planes. Each evaluation solves every route once, in
parallel, each warm-started from the optimum of the nearest size evaluated (a day: from its
trips driven alone at the size evaluated, which is nearer). A size at which some
route cannot be driven is a wall to the search (the descent steps back and moves one size
at a time; the cutting planes search above it); the start is the base vehicle's sizes within the bounds, or
the largest sizes if those cannot drive every route. The answer is the cheapest size
evaluated, every route's solve there converged and verified.

A day (``days = [...]``, ``socp day``'s files) is one route: its trips joined. The common
power of one day's chargers (``charger_kw``) is no outer variable: it is one more column of
that day's convex problem (``G_c <= P t_c`` at every charger, ``P`` within its bounds), its
annualised price per day in the objective beside the energy, so each solve returns the best
charger for the battery it is given, and the optimiser moves the other sizes (the envelope
theorem makes the battery's sensitivity the derivative of the cost with the charger
re-chosen).

Modules: :mod:`.spec` (what a sizing is asked; the sizing file), :mod:`.costs` (what a size
and its energy cost per 100 km), :mod:`.routes` (where the route solves run), :mod:`.search`
(the evaluations, the start, the cutting planes, :func:`size`), :mod:`.descent` (two sizes).
"""

from .costs import COMPONENTS, Prices
from .search import PROFILE_POINTS, Point, SizeResult, size
from .spec import SIZE_FILE_KEYS, SIZE_KEYS, SizingProblem, load_size_file, sizing_problem

__all__ = ["COMPONENTS", "PROFILE_POINTS", "Point", "Prices", "SIZE_FILE_KEYS", "SIZE_KEYS", "SizeResult",
           "SizingProblem", "load_size_file", "size", "sizing_problem"]
