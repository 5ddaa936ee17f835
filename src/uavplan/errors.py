"""Exception types.  Everything a user can cause by bad input is an :class:`InputError`
(a ``ValueError``), which the CLI turns into one line on stderr and exit code 2.

Callers that add context to an error (the file it came from, the mission it is about) decide
by the error's attributes, never by its text: :attr:`InputError.source` says whether the
message already names its file, :class:`PointError` names the point and what is wrong with
it, :class:`MissionError` the mission."""

import copy


class InputError(ValueError):
    """Bad input: a malformed file, an impossible parameter, a point inside a building.

    ``source``: the file whose content is the cause, when the message names it (it starts
    ``"<source>: "``); None otherwise."""

    def __init__(self, *args, source=None):
        super().__init__(*args)
        self.source = None if source is None else str(source)

    def in_file(self, path) -> "InputError":
        """This error as caused by the content of ``path``: itself when it already names its
        file, else a plain InputError whose message starts ``"<path>: "``."""
        if self.source is not None:
            return self
        return InputError(f"{path}: {self}", source=path)

    def reworded(self, message: str) -> "InputError":
        """The same error (its type and attributes) with another message."""
        e = copy.copy(self)
        e.args = (message,)
        return e


def file_error(source, message: str) -> InputError:
    """An :class:`InputError` caused by the content of the file ``source``: ``"<source>: <message>"``."""
    return InputError(f"{source}: {message}", source=source)


class PointError(InputError):
    """A named point (``name``: "start", "goal", "via 2", ...) that cannot be flown from or
    to; ``reason``: "obstacle" (inside one), "clearance" (within the clearance of one),
    "no-fly" (inside a no-fly zone) or "bounds" (outside the world)."""

    def __init__(self, message: str, *, name: str = "", reason: str = ""):
        super().__init__(message)
        self.name, self.reason = name, reason


class MissionError(InputError):
    """Bad values of one mission of a fleet (``mission``: its id): the fleet file holds them."""

    def __init__(self, message: str, *, mission=None):
        super().__init__(message)
        self.mission = mission


class PlanningLimitError(RuntimeError):
    """A resource limit (memory budget of a grid, node limit) that refuses the request."""
