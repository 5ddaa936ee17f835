"""Exception types.  Everything a user can cause by bad input is an :class:`InputError`
(a ``ValueError``), which the CLI turns into one line on stderr and exit code 2."""


class InputError(ValueError):
    """Bad input: a malformed file, an impossible parameter, a point inside a building."""


class PlanningLimitError(RuntimeError):
    """A resource limit (memory budget of a grid, node limit) that refuses the request."""
