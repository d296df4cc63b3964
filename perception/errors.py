"""The project's one exception root, `AraError`, and the perception layer's errors.

`AraError` lives here because perception is the lowest layer of the robot software: planners,
controllers and the twin all import it from this module and subclass it. The command line turns
any `AraError` into one line on stderr and a non-zero exit.
"""


class AraError(Exception):
    """Root of every error this project raises on purpose."""


class InputError(AraError):
    """Bad input from a user or a file: wrong shape, unreadable, out of range."""


class PerceptionError(AraError):
    """Perception could not produce a result from a (valid) input."""
