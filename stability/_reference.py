"""Published reference results shipped with the package (``stability/data/reference``, each file's
sources in its README), for display and for the tests."""

from __future__ import annotations

import csv
from importlib import resources


def table(name: str) -> list[dict[str, str]]:
    """Rows of a reference CSV (``name`` without ``.csv``) as dictionaries."""
    text = resources.files("stability").joinpath("data", "reference", f"{name}.csv").read_text()
    return list(csv.DictReader(text.splitlines()))
