"""Exceptions of the coupled analyses that more than one module raises."""

from __future__ import annotations

__all__ = ["Interrupted"]


class Interrupted(KeyboardInterrupt):
    """A long run stopped by SIGINT (Ctrl-C) or SIGTERM, with what it had computed.

    A KeyboardInterrupt, so that a script that does not catch it stops as on any Ctrl-C; one that
    does finds the finished part in ``partial`` (a FlutterResult over the speeds solved, a
    TimeHistory up to the last step) and where it stopped in ``where``.

    Parameters
    ----------
    where : str
        Where the run stopped ("at 48 m/s", "at t = 0.12 s").
    partial : object or None
        The result of the finished part (None where nothing was finished).
    """

    def __init__(self, where: str, partial=None):
        super().__init__(f"interrupted {where}")
        self.where = where
        self.partial = partial
