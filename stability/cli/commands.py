"""The one-wing commands (``aerowarp static``, ``aerowarp flutter``, ``aerowarp gust``) and ``aerowarp plot``."""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np

import aerowarp

from ..cases import goland, hale, pazy
from ..flutter import flutter_sweep, plot_root_locus, plot_vg
from ..static import static_equilibrium
from ..timedomain import TimeHistory, gust_response
from ..wing import WingModel
from ..exceptions import Interrupted
from ._args import UsageError, add_condition_arguments, count, finite, non_negative, positive, speed_grid
from ._output import print_gust_summary, pyplot, write_note


def _wing_from_args(args):
    """The wing of ``--wing``: a built-in case on the command's lattice, or a wing file on its own
    (``--n-chord``, ``--n-span``, ``--wake-chords`` replace the file's when given). A file that
    cannot be read is a UsageError naming it."""
    extra = {} if getattr(args, "wake_chords", None) is None else {"wake_length_chords": args.wake_chords}
    given = {k: v for k, v in (("n_chord", args.n_chord), ("n_span", args.n_span)) if v is not None}
    if isinstance(args.wing, Path):
        try:
            wing = WingModel.from_table(args.wing, **given, **extra)
        except (ValueError, TypeError, OSError, ImportError) as err:
            raise UsageError(f"argument --wing: {err}") from None
        args.n_chord, args.n_span = wing.n_chord, wing.n_span
        return wing
    lattice = dict(zip(("n_chord", "n_span"), args.built_in_lattice), **given)
    args.n_chord, args.n_span = lattice["n_chord"], lattice["n_span"]
    if args.wing == "pazy":
        return pazy(skin=args.skin == "on", tip_mass=args.tip_mass, **lattice, **extra)
    if args.wing == "hale":
        return hale(**lattice, **extra)
    return goland(**lattice, **extra)


def run_static(args) -> None:
    wing = _wing_from_args(args)
    eq = static_equilibrium(wing, velocity=args.velocity, density=args.density, alpha_deg=args.alpha,
                            gravity=args.gravity, device=args.device)
    print(f"{wing.name}: {args.velocity:g} m/s, rho {args.density:g} kg/m^3, root pitch {args.alpha:g} deg, "
          f"gravity {'on' if args.gravity else 'off'}")
    print(f"  converged in {eq.iterations} coupling iterations "
          f"(aero {eq.timings['aero']:.2f} s, structure {eq.timings['structure']:.2f} s)")
    print(f"  tip displacement (m, G): {np.array2string(eq.tip_displacement, precision=5)}")
    print(f"  lift {eq.lift:.3f} N, aerodynamic force (N, G): {np.array2string(eq.aero_force, precision=4)}")
    print(f"  root reaction force (N, G): {np.array2string(eq.root_force, precision=4)}, "
          f"moment (N m, G): {np.array2string(eq.root_moment, precision=4)}")
    args.out.mkdir(parents=True, exist_ok=True)
    ax = eq.plot()
    path = args.out / "static_equilibrium.png"
    ax.figure.savefig(path, dpi=120)
    data = eq.save(args.out / "static_equilibrium.nc")
    print(f"  data: {data.resolve()} (stability.load); plot: {path.resolve()}")


def run_flutter(args) -> None:
    """``aerowarp flutter``: one wing's flutter sweep, a summary, a CSV and the V-g and root-locus
    plots; an interrupted sweep (Ctrl-C, SIGTERM) writes the speeds it finished."""
    start, stop, step = args.speeds
    speeds = speed_grid(start, stop, step)
    wing = _wing_from_args(args)
    kind = "undeformed (straight)" if args.straight else "deformed"
    print(f"{wing.name}: flutter sweep {speeds[0]:g}-{speeds[-1]:g} m/s in {step:g} m/s steps "
          f"({speeds.size} speeds), rho {args.density:g} kg/m^3, root pitch {args.alpha:g} deg, {kind} "
          f"wing, {args.n_modes} modes, M={args.n_chord} N={args.n_span}")
    t0 = time.perf_counter()
    try:
        res = flutter_sweep(wing, speeds, density=args.density, alpha_deg=args.alpha,
                            deformed=not args.straight, n_modes=args.n_modes, progress=not args.no_progress,
                            gravity=args.gravity, damping_ratio=args.damping, device=args.device)
    except Interrupted as err:
        if err.partial is not None:
            _write_flutter(err.partial, args, wing, kind, note=f"the sweep was interrupted {err.where}")
        raise
    print(f"  {res.summary()}  ({time.perf_counter() - t0:.1f} s)")
    _write_flutter(res, args, wing, kind)


def _write_flutter(res, args, wing, kind: str, note: str | None = None) -> None:
    """The CSV of damping and frequency per mode, and the V-g and root-locus plots; with a note
    (a partial sweep), ``flutter_INCOMPLETE.txt`` beside them says what the files hold."""
    path = args.out / "flutter_modes.csv"
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        n = res.damping.shape[1]
        errors = (np.full(res.damping.shape, np.nan) if res.damping_error is None else res.damping_error)
        writer.writerow(["speed_m_s", "tip_deflection_m", *[f"damping_{j}" for j in range(n)],
                         *[f"frequency_Hz_{j}" for j in range(n)], *[f"damping_error_{j}" for j in range(n)]])
        for v, tip, g, f, e in zip(res.velocities, res.tip_deflection, res.damping, res.frequency_hz, errors):
            writer.writerow([f"{v:g}", f"{tip:.6g}", *[f"{x:.6g}" for x in g], *[f"{x:.6g}" for x in f],
                             *[f"{x:.3g}" for x in e]])
    write_note(args.out / "flutter_INCOMPLETE.txt", note and (
        f"{note}: flutter_modes.csv and the plots hold the {res.velocities.size} speeds finished "
        f"before it ({res.velocities[0]:g}-{res.velocities[-1]:g} m/s)."))
    plt = pyplot()
    axes = plot_vg(res, max_frequency_hz=args.max_frequency)
    axes[0].set_title(f"{wing.name}, {args.alpha:g} deg, {kind}" + (" (partial)" if note else ""))
    res.save(args.out / "flutter.nc")
    axes[0].figure.savefig(args.out / "flutter_vg.png", dpi=120)
    plt.close(axes[0].figure)
    ax = plot_root_locus(res, max_frequency_hz=args.max_frequency)
    ax.figure.savefig(args.out / "flutter_root_locus.png", dpi=120)
    plt.close(ax.figure)
    print(f"  damping and frequency per mode: {path.resolve()}; all of the sweep: flutter.nc "
          "(stability.load); plots flutter_vg.png, flutter_root_locus.png" + (f" ({note})" if note else ""))


_GUSTS = ("1-cos", "sharp", "harmonic", "turbulence")


def add_gust_arguments(parser) -> None:
    """Arguments of ``aerowarp gust`` on an argparse (sub)parser."""
    add_condition_arguments(parser, n_chord=8, n_span=30)
    parser.add_argument("--gust", choices=_GUSTS, default="1-cos", help="gust shape")
    parser.add_argument("--gust-length", type=positive, default=10.0,
                        help="1-cos length, harmonic wavelength or turbulence length scale, chords")
    parser.add_argument("--gust-amplitude", type=finite, default=0.01,
                        help="peak (or rms for turbulence) gust speed, fraction of the free stream")
    parser.add_argument("--seed", type=int, default=0, help="turbulence seed")
    parser.add_argument("--duration", type=positive, required=True, help="simulated time, s")
    parser.add_argument("--dt", type=positive, default=None, help="time step, s (default: a panel per step)")
    parser.add_argument("--max-steps", type=count, default=20000,
                        help="refuse a run of more time steps than this (default 20000)")
    parser.add_argument("--coupling", choices=["strong", "loose"], default="strong")
    parser.add_argument("--free-wake", action="store_true", help="free wake (wake-on-wake induction)")
    parser.add_argument("--wake-chords", type=positive, default=10.0, help="wake length, chords")
    parser.add_argument("--far-wake", type=positive, default=None, metavar="RATIO",
                        help="agglomerate the far wake seen by the wing: blocks up to RATIO times "
                             "their distance from the trailing edge (e.g. 0.25; default exact)")
    parser.add_argument("--rho-inf", type=non_negative, default=0.9, help="generalised-alpha spectral radius")
    parser.add_argument("--gif", action="store_true", help="also write frames and a GIF of the shapes")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _gust_from_args(args, chord: float, x0: float, duration: float, dt: float):
    speed = args.velocity
    amp = args.gust_amplitude * speed
    length = args.gust_length * chord
    if args.gust == "1-cos":
        return aerowarp.OneMinusCosineGust(length=length, amplitude=amp, x0=x0)
    if args.gust == "sharp":
        return aerowarp.SharpEdgedGust(amplitude=amp, x0=x0)
    if args.gust == "harmonic":
        return aerowarp.HarmonicGust(amplitude=amp, wavelength=length, x0=x0)
    return aerowarp.von_karman_turbulence(sigma=amp, length_scale=length, speed=speed,
                                          duration=duration + 4 * chord / speed, dt=dt, seed=args.seed, x0=x0)


def run_gust_cli(args) -> TimeHistory:
    """``aerowarp gust``: one wing and gust from the parsed arguments of :func:`add_gust_arguments`;
    prints the table, writes ``gust_response.csv`` and ``gust_response.png`` (and frames / a GIF
    with ``--gif``); an interrupted run (Ctrl-C, SIGTERM) writes the steps it finished."""
    wing = _wing_from_args(args)
    chord = float(np.mean(wing.chord))
    dt = args.dt or chord / (wing.n_chord * args.velocity)
    n_steps = int(np.ceil(args.duration / dt - 1e-9))
    if n_steps > args.max_steps:
        raise UsageError(f"argument --max-steps: --duration {args.duration:g} s in steps of {dt:.3g} s is "
                         f"{n_steps} steps, more than --max-steps {args.max_steps}")
    gust = _gust_from_args(args, chord, wing.leading_edge_x(), args.duration, dt)
    try:
        hist = gust_response(wing, args.velocity, args.density, args.alpha, gust, args.duration,
                             dt=args.dt, device=args.device, coupling=args.coupling,
                             free_wake=args.free_wake, rho_inf=args.rho_inf, gravity=args.gravity,
                             progress=not args.no_progress, far_wake=args.far_wake,
                             max_steps=args.max_steps)
    except Interrupted as err:
        if err.partial is not None:
            _write_gust(err.partial, args, note=f"the run was interrupted {err.where}")
        raise
    print_gust_summary(hist, f"{wing.name}: {args.velocity:g} m/s, {args.alpha:g} deg, {args.gust} gust")
    _write_gust(hist, args)
    if args.gif:
        every = max(1, hist.time.size // 60)
        hist.frames(args.out / "gust_frames", scale=10.0, gif="gust.gif", every=every)
        print(f"frames and GIF: {(args.out / 'gust_frames').resolve()}")
    return hist


def _write_gust(hist: TimeHistory, args, note: str | None = None) -> None:
    """The histories as ``gust_response.csv`` and the plot; with a note (a partial run),
    ``gust_INCOMPLETE.txt`` beside them says what the files hold."""
    path = args.out / "gust_response.csv"
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["time_s", "tip_x_m", "tip_y_m", "tip_z_m", "lift_N", "root_Fx_N", "root_Fy_N",
                         "root_Fz_N", "root_Mx_Nm", "root_My_Nm", "root_Mz_Nm", "passes"])
        for row in zip(hist.time, hist.tip_displacement, hist.lift, hist.root_force, hist.root_moment,
                       hist.subiterations):
            t, tip, lift, rf, rm, passes = row
            writer.writerow([f"{t:.9g}", *[f"{x:.9g}" for x in tip], f"{lift:.9g}", *[f"{x:.9g}" for x in rf],
                             *[f"{x:.9g}" for x in rm], int(passes)])
    write_note(args.out / "gust_INCOMPLETE.txt", note and (
        f"{note}: gust_response.csv and the plot hold the run up to t = {hist.time[-1]:.6g} s "
        f"({hist.time.size - 1} output steps)."))
    plt = pyplot()
    fig = hist.plot()
    png = args.out / "gust_response.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    data = hist.save(args.out / "gust_response.nc")
    print(f"data: {path.resolve()}, {data.name} (stability.load); plot: {png.resolve()}" + (f" ({note})" if note else ""))


def run_plot(args) -> None:
    """``aerowarp plot STORE``: the map's summary on the terminal and its plot,
    ``<store name>.png`` in ``--out``."""
    from ..maps import open_map

    try:
        result = open_map(args.store)
    except (FileNotFoundError, ValueError) as err:
        raise UsageError(f"argument store: {err}") from None
    print(result.summary())
    fig = result.plot()
    path = args.out / f"{args.store.name.rsplit('.', 1)[0]}.png"
    fig.savefig(path, dpi=120)
    pyplot().close(fig)
    print(f"plot: {path.resolve()}")
