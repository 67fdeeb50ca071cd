"""The README's tour runs as written."""

import re

import pytest
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow
def test_readme_tour_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "no python block in README.md"
    scope: dict = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), scope)
    # the values the tour states beside its lines
    assert abs(scope["res"].flutter_speed - 43.0) < 0.02 * 43.0   # SHARPy, AePW3, 5 deg: 43.0 m/s
    assert scope["sys"].ninputs >= 1 and "gust_w" in scope["sys"].input_labels
