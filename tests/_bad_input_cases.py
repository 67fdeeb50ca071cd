"""The table of bad and edge inputs that ``test_bad_input.py`` runs: each row a call and what it
must give (an error of a type with a message that names the input, a warning, or a valid
answer). Rows are grouped by family; a family's builder returns its rows."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable


@dataclass(frozen=True)
class Case:
    """One input and its expected outcome.

    family : "structural", "aero", "coupled", "time step", "cli", "persistence" or "lost work".
    name : what the row tries. call : the call, no arguments (fixtures are closed over).
    error : (exception type, regex the message must match) or None.
    warns : (warning category, regex) or None.
    check : for a valid answer (or after a warning), a callable on the returned value that
        asserts what the answer must be (None: only that it returns).
    counts_as : the outcome to count where the row's check asserts an error itself (a command
        line's exit status and message).
    """

    family: str
    name: str
    call: Callable
    error: tuple | None = None
    warns: tuple | None = None
    check: Callable | None = field(default=None, repr=False)
    counts_as: str | None = None

    @property
    def outcome(self) -> str:
        if self.counts_as:
            return self.counts_as
        return "error" if self.error else "warning" if self.warns else "valid"
