"""Bad and edge inputs over the public API and the command line, table-driven.

Every row states its expected outcome: a clear error (its type, and a message that names the
input), a warning where the answer is physically doubtful, or a valid answer checked for what it
must be. No row may end in a silent answer: an error row that returns, or a warning row that
does not warn, fails. The count of rows by outcome is printed at the end of the run
(``conftest.py``).
"""

from __future__ import annotations

import dataclasses
import functools
import re
import warnings

import numpy as np
import pytest

import aerowarp
import stability
from _bad_input_cases import Case
from _bad_input_leaf import aero_cases, structural_cases
from stability import (AeroelasticModel, Checkpoint, CheckpointError, CouplingSettings, FlightCondition,
                       LinearSettings, ModelMismatchError)
from stability.cli import main as cli_main
from stability.exceptions import Interrupted

#: outcome counts of the rows run, read by conftest.py's terminal summary
OUTCOMES: dict[str, int] = {}


class _Fixtures:
    """Small wings and results, built on first use (the rows close over them)."""

    @functools.cached_property
    def tiny(self):
        return stability.cases.pazy(skin=True, n_chord=4, n_span=15, wake_length_chords=3.0)

    @functools.cached_property
    def tiny_off(self):
        return stability.cases.pazy(skin=False, n_chord=4, n_span=15, wake_length_chords=3.0)

    @functools.cached_property
    def eq_on(self):
        return stability.static_equilibrium(self.tiny, 30.0, alpha_deg=5.0)

    @functools.cached_property
    def eq_off(self):
        return stability.static_equilibrium(self.tiny_off, 30.0, alpha_deg=5.0)

    @functools.cached_property
    def aft(self):
        """The tiny wing with its elastic axis near the trailing edge: it diverges statically
        between 60 and 90 m/s."""
        return self.tiny.replace(elastic_axis=0.95)


fx = _Fixtures()
GUST = aerowarp.OneMinusCosineGust(length=0.5, amplitude=0.3, x0=-0.1)


def _wing(**changes):
    args = dict(semi_span=6.096, chord=1.8288, elastic_axis=0.33, cg=0.43, mass_per_length=35.71,
                torsional_inertia=8.64, EI_flap=9.77e6, GJ=0.987e6, EI_edge=9.77e8, n_elements=4,
                n_chord=2, n_span=4)
    args.update(changes)
    return stability.WingModel.uniform(**args)


def _cli(*argv):
    """The exit status of the command line (argparse exits with SystemExit)."""
    try:
        return cli_main(list(argv))
    except SystemExit as err:
        return err.code


@dataclasses.dataclass(frozen=True, kw_only=True)
class _InterruptAfter(aerowarp.OneMinusCosineGust):
    """A gust whose evaluation raises KeyboardInterrupt once the run passes ``after`` s: a
    Ctrl-C in the middle of a run, deterministically."""

    after: float = 0.0

    def velocity(self, points, time, speed):
        if time > self.after:
            raise KeyboardInterrupt
        return super().velocity(points, time, speed)



# ------------------------------------------------------------------ coupled
def coupled_cases() -> list[Case]:
    static = stability.static_equilibrium
    return [
        Case("coupled", "negative speed", lambda: static(fx.tiny, -5.0), error=(ValueError, "velocity")),
        Case("coupled", "speed as an array", lambda: static(fx.tiny, np.array([10.0, 20.0])),
             error=(TypeError, "velocity")),
        Case("coupled", "speed as a string", lambda: static(fx.tiny, "30"), error=(TypeError, "velocity")),
        Case("coupled", "NaN density", lambda: static(fx.tiny, 30.0, density=np.nan), error=(ValueError, "density")),
        Case("coupled", "zero density", lambda: static(fx.tiny, 30.0, density=0.0), error=(ValueError, "density")),
        Case("coupled", "infinite root angle", lambda: static(fx.tiny, 30.0, alpha_deg=np.inf),
             error=(ValueError, "alpha_deg")),
        Case("coupled", "gravity as a string", lambda: FlightCondition(30.0, gravity="yes"), error=(TypeError, "gravity")),
        Case("coupled", "root angle past stall", lambda: FlightCondition(30.0, alpha_deg=20.0),
             warns=(UserWarning, "stall")),
        Case("coupled", "negative Anderson memory", lambda: static(fx.tiny, 30.0, memory=-1),
             error=(ValueError, "memory")),
        Case("coupled", "negative tolerance", lambda: static(fx.tiny, 30.0, tol=-1e-7), error=(ValueError, "tol")),
        Case("coupled", "misspelt keyword", lambda: static(fx.tiny, 30.0, tolerance=1e-7),
             error=(TypeError, "tolerance")),
        Case("coupled", "settings of the wrong kind", lambda: static(fx.tiny, 30.0, settings=LinearSettings()),
             error=(TypeError, "StaticSettings")),
        Case("coupled", "a start from another wing", lambda: static(fx.tiny, 31.0, alpha_deg=5.0, initial=fx.eq_off),
             error=(ModelMismatchError, "another model")),
        Case("coupled", "a start at another root angle", lambda: static(fx.tiny, 31.0, alpha_deg=3.0, initial=fx.eq_on),
             error=(ModelMismatchError, "another model")),
        Case("coupled", "a linear model from another wing's equilibrium",
             lambda: stability.linear_model(fx.tiny, 31.0, alpha_deg=5.0, equilibrium=fx.eq_off, n_modes=4),
             error=(ModelMismatchError, "another model")),
        Case("coupled", "elastic axis in metres beyond the chord", lambda: _wing(elastic_axis=1.5),
             error=(ValueError, "elastic_axis")),
        Case("coupled", "zero chord", lambda: _wing(chord=0.0), error=(ValueError, "chord")),
        Case("coupled", "zero spanwise panels", lambda: fx.tiny.replace(n_span=0), error=(ValueError, "n_span")),
        Case("coupled", "lattice coarser than the beam", lambda: fx.tiny.replace(n_span=3),
             error=(ValueError, "coarser than the beam")),
        Case("coupled", "a model asked for another angle",
             lambda: static(AeroelasticModel(fx.tiny, 5.0), 30.0, alpha_deg=3.0), error=(ModelMismatchError, "alpha_deg")),
        Case("coupled", "a model from a string", lambda: AeroelasticModel("pazy"), error=(TypeError, "wing")),
        Case("coupled", "speeds decreasing", lambda: stability.flutter_sweep(fx.tiny, [40.0, 30.0], alpha_deg=5.0),
             error=(ValueError, "velocities")),
        Case("coupled", "more tracked modes than modes",
             lambda: stability.flutter_sweep(fx.tiny, [30.0, 40.0], n_modes=4, n_tracked=6), error=(ValueError, "n_tracked")),
        Case("coupled", "damping ratio of one", lambda: stability.linear_model(fx.tiny, 30.0, damping_ratio=1.0),
             error=(ValueError, "damping_ratio")),
        Case("coupled", "negative reduced frequency", lambda: LinearSettings(krylov_frequencies=(0.0, -0.4)),
             error=(ValueError, "krylov_frequencies")),
        Case("coupled", "balancing without stabilisation", lambda: LinearSettings(stabilise=False),
             error=(ValueError, "stabilise")),
        Case("coupled", "an onset found across a gap in the speeds",
             lambda: stability.flutter_sweep(fx.tiny, [30.0, 34.0, 38.0, 42.0, 54.0, 58.0], alpha_deg=0.0,
                                             deformed=False, n_modes=8),
             warns=(UserWarning, "interpolated across a gap of 12 m/s"),
             check=lambda res: res.flutter_speed is not None and 42.0 < res.flutter_speed < 54.0),
        Case("coupled", "a wing at rest at zero angle", lambda: static(fx.tiny, 30.0, alpha_deg=0.0),
             check=lambda eq: np.abs(eq.tip_displacement).max() < 1e-9 and abs(eq.lift) < 1e-9),
    ]


# ------------------------------------------------------------------ time step
def time_step_cases() -> list[Case]:
    gust = stability.gust_response
    return [
        Case("time step", "a step of one second over a 10 ms run",
             lambda: gust(fx.tiny, 30.0, 1.225, 5.0, GUST, 0.01, dt=1.0), error=(ValueError, "dt = 1 s")),
        Case("time step", "a step of 0.1 us: ten million steps",
             lambda: gust(fx.tiny, 30.0, 1.225, 5.0, GUST, 1.0, dt=1e-7), error=(ValueError, "max_steps")),
        Case("time step", "three panels a step",
             lambda: stability.AeroelasticStepper(fx.tiny, 30.0, 1.225, 5.0, GUST, CouplingSettings(dt=2.5e-3),
                                                  equilibrium=fx.eq_on),
             warns=(UserWarning, "panels of travel")),
        Case("time step", "a gust shorter than two steps",
             lambda: stability.AeroelasticStepper(fx.tiny, 30.0, 1.225, 5.0,
                                                  aerowarp.OneMinusCosineGust(length=0.01, amplitude=0.3),
                                                  equilibrium=fx.eq_on),
             warns=(UserWarning, "less than two steps")),
        Case("time step", "negative duration", lambda: gust(fx.tiny, 30.0, 1.225, 5.0, GUST, -0.1),
             error=(ValueError, "duration")),
        Case("time step", "no output step", lambda: gust(fx.tiny, 30.0, 1.225, 5.0, GUST, 0.01, output_every=0),
             error=(ValueError, "output_every")),
        Case("time step", "a gust that is not an aerowarp.Gust", lambda: gust(fx.tiny, 30.0, 1.225, 5.0, 0.3, 0.01),
             error=(TypeError, "gust")),
        Case("time step", "an equilibrium of another wing",
             lambda: gust(fx.tiny, 30.0, 1.225, 5.0, GUST, 0.005, equilibrium=fx.eq_off),
             error=(ModelMismatchError, "another model")),
        Case("time step", "an equilibrium at another speed",
             lambda: gust(fx.tiny, 31.0, 1.225, 5.0, GUST, 0.005, equilibrium=fx.eq_on),
             error=(ModelMismatchError, "velocity=31")),
        Case("time step", "spectral radius above one", lambda: CouplingSettings(rho_inf=1.5), error=(ValueError, "rho_inf")),
        Case("time step", "a coupling that does not exist", lambda: CouplingSettings(coupling="tight"),
             error=(ValueError, "coupling")),
        Case("time step", "a misspelt keyword", lambda: gust(fx.tiny, 30.0, 1.225, 5.0, GUST, 0.01, timestep=1e-4),
             error=(TypeError, "timestep")),
    ]


# ------------------------------------------------------------------ persistence
def _checkpoint_file(tmp_path, cut: bool):
    run = stability.AeroelasticStepper(fx.tiny, 30.0, 1.225, 5.0, GUST, CouplingSettings(trim=False),
                                       equilibrium=fx.eq_on)
    run.step()
    path = tmp_path / "run.npz"
    run.checkpoint().save(path)
    if cut:
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 3])
    return path


def persistence_cases(tmp_path) -> list[Case]:
    def restore_other_gust():
        back = Checkpoint.load(_checkpoint_file(tmp_path, cut=False))
        other = stability.AeroelasticStepper(fx.tiny, 30.0, 1.225, 5.0, dataclasses.replace(GUST, amplitude=0.6),
                                             CouplingSettings(trim=False), equilibrium=fx.eq_on)
        other.restore(back)

    def not_a_checkpoint():
        np.savez(tmp_path / "other.npz", q=np.zeros(3))
        return Checkpoint.load(tmp_path / "other.npz")

    return [
        Case("persistence", "a truncated checkpoint file",
             lambda: Checkpoint.load(_checkpoint_file(tmp_path, cut=True)), error=(CheckpointError, "run.npz")),
        Case("persistence", "an npz that is no checkpoint", not_a_checkpoint, error=(CheckpointError, "not a checkpoint")),
        Case("persistence", "a checkpoint of a run with another gust", restore_other_gust,
             error=(ModelMismatchError, "gust")),
        Case("persistence", "a checkpoint round trip keeps the run's identity",
             lambda: Checkpoint.load(_checkpoint_file(tmp_path, cut=False)),
             check=lambda c: (c.velocity, c.density, c.alpha_deg, c.gravity) == (30.0, 1.225, 5.0, False) and c.model_key),
    ]


# ------------------------------------------------------------------ lost work
def lost_work_cases(monkeypatch) -> list[Case]:
    def interrupted_gust():
        stop = _InterruptAfter(length=0.5, amplitude=0.3, x0=-0.1, after=0.004)
        stability.gust_response(fx.tiny, 30.0, 1.225, 5.0, stop, 0.05, trim=False, equilibrium=fx.eq_on)

    def interrupted_sweep():
        import stability.aeroelastic as lin

        calls = [0]
        original = lin.linearise

        def linearise(*args, **kwargs):
            calls[0] += 1
            if calls[0] == 3:
                raise KeyboardInterrupt
            return original(*args, **kwargs)

        monkeypatch.setattr(lin, "linearise", linearise)
        stability.flutter_sweep(fx.tiny, [30.0, 32.0, 34.0, 36.0], alpha_deg=5.0, n_modes=4)

    def interrupt_check(err):
        return err.partial is not None and err.partial.time.size >= 5 and err.partial.time[-1] <= 0.004 + 1e-12

    return [
        Case("lost work", "Ctrl-C in a gust run keeps the steps done", interrupted_gust,
             error=(Interrupted, "interrupted at t = "), check=interrupt_check),
        Case("lost work", "Ctrl-C in a deformed sweep keeps the speeds done", interrupted_sweep,
             error=(Interrupted, "at 34 m/s"),
             check=lambda err: list(err.partial.velocities) == [30.0, 32.0]),
        Case("lost work", "a deformed sweep that meets a static divergence keeps the speeds before it",
             lambda: stability.flutter_sweep(fx.aft, [30.0, 45.0, 90.0], alpha_deg=5.0, n_modes=4),
             warns=(UserWarning, "static equilibrium failed at 90 m/s"),
             check=lambda res: list(res.velocities) == [30.0, 45.0]
             and [e.kind for e in res.onsets][-1] == "divergence" and res.onsets[-1].speed == 90.0),
    ]


# ------------------------------------------------------------------ command line
def cli_cases(tmp_path, capsys, monkeypatch) -> list[Case]:
    out = ["--out", str(tmp_path / "out")] if tmp_path is not None else []

    def one_line_error(option):
        def check(code):
            err = capsys.readouterr().err.strip().splitlines()
            assert code == 2, code
            assert len(err) == 1 and option in err[0] and "Traceback" not in err[0], err
            return True
        return check

    def partial_flutter():
        import stability.cli.commands as commands

        def sweep(wing, speeds, **kwargs):
            done = stability.flutter_sweep(wing, speeds[:2], alpha_deg=0.0, deformed=False, n_modes=4)
            raise Interrupted(f"at {speeds[2]:g} m/s", done)

        monkeypatch.setattr(commands, "flutter_sweep", sweep)
        code = _cli("flutter", "--n-chord", "4", "--n-span", "15", "--speeds", "30", "40", "2", "--n-modes", "4",
                    "--no-progress", *out)
        return code

    def partial_written(code):
        note = (tmp_path / "out" / "flutter_INCOMPLETE.txt").read_text()
        rows = (tmp_path / "out" / "flutter_modes.csv").read_text().strip().splitlines()
        return code == 130 and "interrupted at 34 m/s" in note and len(rows) == 3

    return [
        Case("cli", "a step larger than the range", lambda: _cli("flutter", "--speeds", "20", "90", "100", *out),
             check=one_line_error("--speeds"), counts_as="error"),
        Case("cli", "START above STOP", lambda: _cli("flutter", "--speeds", "90", "20", "1", *out),
             check=one_line_error("--speeds"), counts_as="error"),
        Case("cli", "negative speed", lambda: _cli("static", "--velocity", "-5", *out), check=one_line_error("--velocity"), counts_as="error"),
        Case("cli", "speed not a number", lambda: _cli("static", "--velocity", "fast", *out),
             check=one_line_error("--velocity"), counts_as="error"),
        Case("cli", "NaN density", lambda: _cli("static", "--velocity", "30", "--density", "nan", *out),
             check=one_line_error("--density"), counts_as="error"),
        Case("cli", "zero chordwise panels", lambda: _cli("static", "--velocity", "30", "--n-chord", "0", *out),
             check=one_line_error("--n-chord"), counts_as="error"),
        Case("cli", "damping ratio of 1.5", lambda: _cli("flutter", "--damping", "1.5", *out),
             check=one_line_error("--damping"), counts_as="error"),
        Case("cli", "an output folder that cannot be written",
             lambda: _cli("static", "--velocity", "30", "--out", "/proc/aerowarp-no/such"), check=one_line_error("--out"), counts_as="error"),
        Case("cli", "a one-second step", lambda: _cli("gust", "--velocity", "30", "--duration", "0.01", "--dt", "1", *out),
             check=one_line_error("dt = 1 s"), counts_as="error"),
        Case("cli", "ten million steps", lambda: _cli("gust", "--velocity", "30", "--duration", "1", "--dt", "1e-7", *out),
             check=one_line_error("--max-steps"), counts_as="error"),
        Case("cli", "a lattice coarser than the beam", lambda: _cli("static", "--velocity", "30", "--n-span", "3", *out),
             check=one_line_error("n_span"), counts_as="error"),
        Case("cli", "an interrupted flutter sweep writes the speeds it finished", partial_flutter,
             check=partial_written),
    ]


FAMILIES = ("structural", "aero", "coupled", "time step", "persistence", "lost work", "cli")


def _cases(family, tmp_path, capsys, monkeypatch):
    return {"structural": structural_cases, "aero": aero_cases, "coupled": coupled_cases,
            "time step": time_step_cases,
            "persistence": lambda: persistence_cases(tmp_path),
            "lost work": lambda: lost_work_cases(monkeypatch),
            "cli": lambda: cli_cases(tmp_path, capsys, monkeypatch)}[family]()


def _names(family):
    """The row names of a family, for the test ids (built with stand-in fixtures: the calls are
    not made)."""
    return [c.name for c in _cases(family, None, None, None)]


_ROWS = [(family, i, name) for family in FAMILIES for i, name in enumerate(_names(family))]


@pytest.mark.parametrize("family, index, name", _ROWS, ids=[f"{f}: {n}" for f, _, n in _ROWS])
def test_bad_input(family, index, name, tmp_path, capsys, monkeypatch):
    case = _cases(family, tmp_path, capsys, monkeypatch)[index]
    assert case.name == name
    if case.error:
        kind, pattern = case.error
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")       # the error is the outcome under test
            with pytest.raises(kind, match=pattern) as err:
                case.call()
        if case.check is not None:
            assert case.check(err.value), f"{name}: the error's content"
    elif case.warns:
        kind, pattern = case.warns
        with pytest.warns(kind, match=pattern):
            value = case.call()
        if case.check is not None:
            assert case.check(value), f"{name}: the answer after the warning"
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("error")        # a valid answer comes without a warning
            value = case.call()
        if case.check is not None:
            assert case.check(value), f"{name}: the answer"
    OUTCOMES[case.outcome] = OUTCOMES.get(case.outcome, 0) + 1


def test_every_error_row_names_something():
    """An error row's pattern is a word of the input or of the failed check, not a bare type."""
    for family, index, name in _ROWS:
        case = _cases(family, None, None, None)[index]
        if case.error:
            assert re.search(r"[A-Za-z_]{2,}", case.error[1]), (family, name)
