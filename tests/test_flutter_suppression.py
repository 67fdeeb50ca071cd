"""examples/flutter_suppression.py run small: the twist-rate law raises the deformed Pazy's onset
and stops the flutter in the nonlinear time march (the control-surface issue's check)."""

import runpy
from pathlib import Path

import numpy as np
import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "flutter_suppression.py"


@pytest.mark.slow
def test_flutter_suppression_example(capsys):
    # the example's lattice (8 x 20, 8 modes), a 3 m/s sweep step and 0.2 s nonlinear runs: about
    # 2 min of CPU (4 min wall on a machine shared with other runs)
    out = runpy.run_path(str(EXAMPLE))["main"](["--speeds", "36", "81", "3", "--duration", "0.2"])
    assert "raises the onset by" in capsys.readouterr().out
    open_onset, open_hz = out["open"]["onset"]
    closed_onset, _ = out["closed"]["onset"]
    # the open-loop onset is the hump mode's: 42.97 m/s, 33.36 Hz at the main job's lattice (16 x 30,
    # docs/pazy_flutter_events.csv); 42.02 m/s, 33.89 Hz at this one (the example's output, the
    # same as flutter_sweep's at 2 m/s steps), so 1 m/s and 5 %
    assert open_onset == pytest.approx(42.0, abs=1.0)
    assert open_hz == pytest.approx(33.9, rel=0.05)
    # the issue: the controller raises the onset by at least 5 m/s. Measured (example's output):
    # closed-loop onset 77.56 m/s, 13.22 Hz (the low-frequency bending-torsion mode; the hump is
    # gone), a raise of 35.5 m/s; open loop the second onset is at 71.39 m/s, 15.39 Hz
    assert closed_onset - open_onset >= 5.0
    # the same law on the 14-mode model (spillover): largest real part -1.60 1/s at the design
    # speed (46 m/s), -0.57 at 75 m/s and +0.14 at 78 m/s (the same closed-loop onset)
    assert out["checks"][46.0] < 0
    below = max(v for v in out["checks"] if v < closed_onset)
    assert out["checks"][below] < 0
    # nonlinear, 3 m/s above the open-loop onset (45.02 m/s), started by a 5-chord 1-cos gust at
    # 1 % of the speed: the tip twist's oscillation grows at +1.93 1/s (32.2 Hz) open loop and
    # decays at -3.56 1/s (32.7 Hz) closed loop (the linear model's eigenvalue there: +2.79 1/s
    # open, -2.75 1/s closed); the flap moves up to 0.59 deg
    assert out["rates"]["open"] > 0
    assert out["rates"]["closed"] < 0
    assert np.isfinite(out["nonlinear"]["closed"]["twist"]).all()
