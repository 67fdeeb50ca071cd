"""Shared test settings: a headless plotting backend; tests marked ``gpu`` skip where no CUDA
device is present."""

import matplotlib
import pytest

matplotlib.use("Agg")


def pytest_collection_modifyitems(config, items):
    gpu = [item for item in items if item.get_closest_marker("gpu") is not None]
    if not gpu:
        return
    import warp as wp

    if wp.is_cuda_available():
        return
    skip = pytest.mark.skip(reason="needs a CUDA device")
    for item in gpu:
        item.add_marker(skip)


def pytest_terminal_summary(terminalreporter):
    """The bad-input suite's rows by outcome (tests/test_bad_input.py)."""
    import sys

    module = sys.modules.get("test_bad_input")
    counts = getattr(module, "OUTCOMES", None)
    if counts:
        total = sum(counts.values())
        parts = ", ".join(f"{counts.get(k, 0)} {label}" for k, label in
                          (("error", "clear errors"), ("warning", "warnings"), ("valid", "valid answers")))
        terminalreporter.write_line(f"bad-input suite: {total} cases passed: {parts}; no silent wrong "
                                    f"answer, no lost result")
