"""Flutter suppression on the deformed Pazy wing: one continuous-time twist-rate law, its
closed-loop eigenvalues over a speed sweep, and the nonlinear time march above the open-loop onset.

The Pazy wing at 5 deg root pitch (skin on) flutters in its hump mode: two modes near 31 and
38 Hz draw together as the static deflection grows, and one goes unstable near 42 m/s (34 Hz)
and restabilises near 49 m/s; a low-frequency bending-torsion mode goes unstable near 71-74 m/s
(15 Hz). A trailing-edge flap over 35-50 cm of the 55 cm semi-span (hinge at 75 % chord) is
driven by band-passed feedback of the tip's twist rate (rotation about the span axis y, G)::

    K(s) = k (s / w) 2 z w s / (s^2 + 2 z w s + w^2)     (flap, rad, per tip twist, rad)

a rate feedback, ``j k`` at the design frequency ``w``, with no response to a steady twist and a
constant gain ``2 z k`` far above ``w``. The law is designed once, at one speed inside the
open-loop hump (``--design-speed``): ``w`` is the unstable mode's frequency there, ``z`` the
band-pass's damping (``--bandwidth``), and ``k`` moves that eigenvalue, to first order (its
sensitivity to the feedback from the plant's left and right eigenvectors), to the damping ratio
``--target-damping``. The same continuous-time law is then sampled (Tustin, with one step of
computing delay: the measurement of a step is known once it is solved) at the aerodynamic step
of every speed, which is one chordwise panel of travel and so changes with the speed.

The closed-loop eigenvalues over the speed sweep give the closed-loop onset: the structural
modes are tracked as ``flutter_sweep`` tracks them (their modal content, then nearness), the
crossings of their damping interpolated; the largest real part among all eigenvalues (the
controller's and the wake's included) is checked at every speed, so no instability outside the
tracked modes is missed. The loop is checked on a model with more structural modes than the
design model (``--check-modes``: spillover to the modes the design did not see). Finally the
nonlinear time march (``gust_response``) 3 m/s above the open-loop onset, started by a short
1-cos gust, with and without the controller: the growth rate of the tip twist's oscillation at
the flutter frequency after the gust has passed (a matrix-pencil fit of damped exponentials to
the record, ``growth_rate``) is positive open loop and negative closed loop. The runs agglomerate
the far wake (``far_wake=0.25``, docs/uvlm.md), several times faster at a small change of the loads.

    python examples/flutter_suppression.py [--plot control_flutter.png]
"""

import argparse

import control
import numpy as np

import aerowarp
import stability
from stability import ControlSurface
from stability.flutter import find_events, select_structural_modes, track_modes

SENSOR = "rot_y@100%"
SURFACE = "flap"


def structural_block(sys, n_modes: int) -> slice:
    """The positions of the modal states ``eta0..`` and ``eta_dot0..`` among ``sys``'s states."""
    start = list(sys.state_labels).index("eta0")
    return slice(start, start + 2 * n_modes)


def eigen(A: np.ndarray, dt: float):
    """Continuous-time eigenvalues ``log(z) / dt`` (rad/s) of the discrete ``A``, right and left
    eigenvectors; the wake's pure delays (z = 0) go to -inf."""
    z, right = np.linalg.eig(A)
    left = np.linalg.inv(right).conj().T
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(z.astype(complex)) / dt
    s[~np.isfinite(s)] = -np.inf
    return s, z, right, left


def twist_rate_law(plant, n_modes: int, bandwidth: float, target_damping: float):
    """The band-passed twist-rate law of ``plant`` (the discrete model at the design speed,
    input the flap, output the tip twist): ``K(s) = k (s/w) 2 z w s / (s^2 + 2 z w s + w^2)``
    with ``w`` the least-damped structural mode's frequency, ``z = bandwidth`` and ``k`` from
    the mode's first-order sensitivity to the feedback so that its damping ratio becomes
    ``target_damping``. Returns the continuous ``control.StateSpace`` and what it was made of."""
    A, B, C = (np.asarray(m) for m in (plant.A, plant.B, plant.C))
    s, z, right, left = eigen(A, plant.dt)
    idx = select_structural_modes(s, right, structural_block(plant, n_modes), n_modes, left)
    i = idx[np.argmax(s[idx].real)]
    # d(z_i)/dk of the loop u = k y, as ds = dz / (z dt) (the feedthrough D is second order)
    dz = (left[:, i].conj() @ B[:, 0]) * (C[0] @ right[:, i]) / (left[:, i].conj() @ right[:, i])
    sensitivity = dz / (z[i] * plant.dt)
    w = float(s[i].imag)
    shape = control.tf([2 * bandwidth, 0, 0], [1, 2 * bandwidth * w, w * w])   # (s/w) * band-pass
    move = -target_damping * abs(s[i]) - s[i].real              # wanted change of Re(s_i), 1/s
    k = move / float((sensitivity * complex(shape(s[i]))).real)
    law = control.ss(k * shape, inputs=[SENSOR], outputs=[SURFACE], name="twist_rate")
    return law, dict(frequency_hz=w / (2 * np.pi), gain=k, open_damping=float(-s[i].real / abs(s[i])),
                     phase_deg=float(np.degrees(np.angle(-1 / sensitivity))))


def sampled(law, dt: float) -> control.StateSpace:
    """``law`` sampled at ``dt`` (Tustin) with one step of computing delay on its feedthrough,
    ``u[k] = C x[k] + D y[k-1]``: strictly proper, so the linear loop below and the time march
    (``gust_response(controller=...)``) close the same discrete loop."""
    d = control.sample_system(law, dt, method="bilinear")
    A, B, C, D = (np.asarray(m) for m in (d.A, d.B, d.C, d.D))
    n, m = A.shape[0], B.shape[1]
    A = np.block([[A, np.zeros((n, m))], [np.zeros((m, n + m))]])
    B = np.vstack([B, np.eye(m)])
    C = np.hstack([C, D])
    return control.ss(A, B, C, np.zeros((C.shape[0], m)), dt, inputs=list(law.input_labels),
                      outputs=list(law.output_labels), name="twist_rate_sampled")


def loop_modes(plant, n_modes: int, controller=None):
    """All eigenvalues (rad/s) of the open (``controller`` None) or closed loop, and its
    ``n_modes`` structural modes with their modal shapes (as ``flutter_sweep`` picks them)."""
    loop = plant if controller is None else control.feedback(plant, controller, sign=+1)
    s, _, right, left = eigen(np.asarray(loop.A), plant.dt)
    block = structural_block(plant, n_modes)
    idx = select_structural_modes(s, right, block, n_modes, left)
    return s, s[idx], right[block.start:block.start + n_modes, idx]


def loop_sweep(plants: dict, n_modes: int, law=None) -> dict:
    """Tracked modes, events and the largest real part at each speed of ``plants`` ({speed:
    discrete plant}), open loop (``law`` None) or closed by ``law`` sampled at each plant's dt."""
    speeds = np.array(sorted(plants))
    picked, shapes, largest = [], [], []
    for v in speeds:
        controller = None if law is None else sampled(law, plants[v].dt)
        s, lam, shape = loop_modes(plants[v], n_modes, controller)
        picked.append(lam)
        shapes.append(shape)
        largest.append(float(s.real.max()))
    tracked = track_modes(picked, shapes)
    damping = -tracked.real / np.abs(tracked)
    frequency = tracked.imag / (2 * np.pi)
    events = find_events(speeds, damping, frequency)
    return dict(speeds=speeds, damping=damping, frequency_hz=frequency, events=events,
                largest_real=np.array(largest), onset=first_onset(speeds, np.array(largest), events))


def first_onset(speeds, largest, events):
    """(speed, frequency_hz) of the first loss of stability: the first onset of a tracked mode,
    unless an eigenvalue outside the tracked modes crosses first (then the crossing of the
    largest real part, interpolated, and NaN frequency); None if stable throughout."""
    onsets = [e for e in events if e.kind == "onset"]
    unstable = np.flatnonzero(largest > 0)
    if unstable.size and unstable[0] > 0:
        i = unstable[0]
        crossing = speeds[i - 1] + (speeds[i] - speeds[i - 1]) * largest[i - 1] / (largest[i - 1] - largest[i])
        if not onsets or onsets[0].speed > speeds[i]:
            return float(crossing), float("nan")
    return (onsets[0].speed, onsets[0].frequency_hz) if onsets else None


def growth_rate(time, signal, start: float, frequency_hz: float, order: int = 10) -> tuple[float, float]:
    """The growth rate (1/s) and frequency (Hz) of the oscillation of ``signal`` near
    ``frequency_hz`` after ``start`` (s), by the matrix-pencil method: the record, less its mean,
    sampled about ten times a period of ``frequency_hz``, is fitted by ``order`` damped
    exponentials (a truncated SVD of its Hankel matrix); of those within 30 % of
    ``frequency_hz``, the one with the largest amplitude at the end of the record. A peak-to-peak
    log decrement would mix the two modes near the flutter frequency (the hump mode and the
    bending mode it couples with) that beat in a short record."""
    dt = float(time[1] - time[0])
    step = max(1, int(round(1 / (10 * frequency_hz * dt))))
    x = signal[time >= start][::step]
    x = x - x.mean()
    n, half = x.size, x.size // 2
    hankel = np.array([x[i:i + half + 1] for i in range(n - half)])
    basis = np.linalg.svd(hankel, full_matrices=False)[2][:order].T
    z = np.linalg.eigvals(np.linalg.pinv(basis[:-1]) @ basis[1:])
    amplitude = np.linalg.lstsq(z[None, :] ** np.arange(n)[:, None], x.astype(complex), rcond=None)[0]
    s = np.log(z.astype(complex)) / (dt * step)
    f = s.imag / (2 * np.pi)
    band = np.flatnonzero((f > 0.7 * frequency_hz) & (f < 1.3 * frequency_hz))
    if band.size == 0:
        raise ValueError(f"no oscillation near {frequency_hz:.3g} Hz after t = {start:g} s")
    i = band[np.argmax(np.abs(amplitude[band]) * np.abs(z[band]) ** (n - 1))]
    return float(s[i].real), float(f[i])


def tip_twist(history, beam) -> np.ndarray:
    """The tip's rotation about y (G) at each stored step, rad: what the controller measures
    (``rot_y@100%``, the beam's rotation degrees of freedom)."""
    from stability.mapping import span_nodes

    i, j, t = span_nodes(beam, 1.0)
    return np.array([(1 - t) * s.q[6 * i + 4] + t * s.q[6 * j + 4] for s in history.beam_states])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alpha", type=float, default=5.0, help="root pitch, deg")
    parser.add_argument("--n-chord", type=int, default=8)
    parser.add_argument("--n-span", type=int, default=20)
    parser.add_argument("--modes", type=int, default=8, help="structural modes of the design and sweep models")
    parser.add_argument("--check-modes", type=int, default=14,
                        help="structural modes of the model the closed loop is checked on (spillover)")
    parser.add_argument("--speeds", type=float, nargs=3, default=[36.0, 84.0, 2.0], metavar=("FROM", "TO", "STEP"),
                        help="the sweep, m/s")
    parser.add_argument("--design-speed", type=float, default=46.0, help="m/s, inside the open-loop hump")
    parser.add_argument("--bandwidth", type=float, default=0.5, help="damping ratio of the band-pass")
    parser.add_argument("--target-damping", type=float, default=0.02,
                        help="damping ratio the design gives the flutter mode at the design speed (first order)")
    parser.add_argument("--above", type=float, default=3.0, help="the nonlinear runs' speed above the open-loop onset, m/s")
    parser.add_argument("--duration", type=float, default=0.3, help="of each nonlinear run, s")
    parser.add_argument("--no-nonlinear", action="store_true", help="the linear closed loop only")
    parser.add_argument("--plot", default=None, help="write the damping and the histories to this PNG")
    args = parser.parse_args(argv)

    wing = stability.cases.pazy(n_chord=args.n_chord, n_span=args.n_span).replace(
        control_surfaces=(ControlSurface(SURFACE, (0.35, 0.50), 0.75, max_deflection_deg=10.0),))
    model = stability.AeroelasticModel(wing, args.alpha)

    def plant(v, n_modes, equilibrium=None):
        lin = stability.linear_model(model, v, n_modes=n_modes, sensors=(1.0,), equilibrium=equilibrium)
        return lin, lin.statespace(inputs=[SURFACE], outputs=[SENSOR])

    lo, hi, step = args.speeds
    speeds = np.arange(lo, hi + 1e-9, step)
    plants, equilibria, eq = {}, {}, None
    for v in speeds:
        lin, plants[float(v)] = plant(float(v), args.modes, eq)
        eq = equilibria[float(v)] = lin.equilibrium
    near = min(equilibria, key=lambda v: abs(v - args.design_speed))
    _, design_plant = plant(args.design_speed, args.modes, equilibria[near])
    law, design = twist_rate_law(design_plant, args.modes, args.bandwidth, args.target_damping)
    open_loop = loop_sweep(plants, args.modes)
    closed_loop = loop_sweep(plants, args.modes, law)

    print(f"{wing.name}, {args.alpha:g} deg, lattice {args.n_chord} x {args.n_span}, {args.modes} modes; "
          f"flap 35-50 cm, hinge 75 %; tip twist-rate feedback designed at {args.design_speed:g} m/s "
          f"(mode at {design['frequency_hz']:.2f} Hz, damping {design['open_damping']:+.4f}, wanted phase "
          f"{design['phase_deg']:.0f} deg, gain k = {design['gain']:.3f} rad/rad)")
    print(f"{'':14s}{'onset, m/s':>12s}{'frequency, Hz':>15s}   events")
    for label, res in (("open loop", open_loop), ("closed loop", closed_loop)):
        onset = res["onset"]
        text = "; ".join(f"{e.kind} {e.speed:.2f} m/s {e.frequency_hz:.2f} Hz" for e in res["events"])
        if onset is None:
            print(f"{label:14s}{'none':>12s}{'':>15s}   stable over {lo:g}-{hi:g} m/s")
        else:
            print(f"{label:14s}{onset[0]:12.2f}{onset[1]:15.2f}   {text}")
    result = dict(open=open_loop, closed=closed_loop, design=design, law=law)
    if open_loop["onset"] is None or closed_loop["onset"] is None:
        raise RuntimeError("an onset is outside the sweep: widen --speeds")
    result["raise"] = closed_loop["onset"][0] - open_loop["onset"][0]
    print(f"  the law raises the onset by {result['raise']:.2f} m/s")

    # spillover: the same law on a richer model, at the design speed and around the closed-loop onset
    onset = closed_loop["onset"][0]
    below = float(speeds[speeds < onset].max())
    above = float(speeds[speeds > onset].min())
    checks = {}
    for v in sorted({args.design_speed, below, above}):
        start = equilibria[min(equilibria, key=lambda u: abs(u - v))]
        _, rich = plant(v, args.check_modes, start)
        s, _, _ = loop_modes(rich, args.check_modes, sampled(law, rich.dt))
        checks[v] = float(s.real.max())
    print(f"  on the {args.check_modes}-mode model: largest real part of the closed loop's eigenvalues "
          + ", ".join(f"{r:+.2f} 1/s at {v:g} m/s" for v, r in checks.items()))
    result["checks"] = checks

    if not args.no_nonlinear:
        v = open_loop["onset"][0] + args.above
        chord = float(wing.chord[0])
        gust = aerowarp.OneMinusCosineGust(length=5 * chord, amplitude=0.01 * v, x0=-chord)
        dt = float(design_plant.dt) * args.design_speed / v      # one chordwise panel of travel
        equilibrium = stability.static_equilibrium(model, v, initial=equilibria[near])
        runs, rates, frequencies = {}, {}, {}
        for label, extra in (("open", {}), ("closed", {"controller": sampled(law, dt)})):
            hist = stability.gust_response(model, v, 1.225, None, gust, args.duration, equilibrium=equilibrium,
                                           far_wake=0.25, **extra)
            twist = tip_twist(hist, model.beam)
            runs[label] = dict(time=hist.time, twist=twist - twist[0], history=hist)
            # after the gust has passed the wing (its length and the chord) and two flutter periods
            start = (5 * chord + 2 * chord) / v + 2 / design["frequency_hz"]
            rates[label], frequencies[label] = growth_rate(hist.time, twist, start, design["frequency_hz"])
        flap = np.abs(runs["closed"]["history"].deflections_deg[SURFACE] -
                      runs["closed"]["history"].deflections_deg[SURFACE][0]).max()
        print(f"  nonlinear at {v:.2f} m/s (open-loop onset + {args.above:g}), 1-cos gust of 5 chords at 1 %: "
              f"the tip twist's oscillation grows at {rates['open']:+.2f} 1/s ({frequencies['open']:.1f} Hz) open loop, "
              f"{rates['closed']:+.2f} 1/s ({frequencies['closed']:.1f} Hz) closed loop "
              f"(flap up to {flap:.2f} deg)")
        result.update(nonlinear=runs, rates=rates, frequencies=frequencies, nonlinear_speed=v)

    if args.plot:
        plot(result, args.plot)
    return result


def plot(result: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 2 if "nonlinear" in result else 1
    fig, axes = plt.subplots(rows, 1, figsize=(7, 3.6 * rows), squeeze=False)
    ax = axes[0, 0]
    for label, style in (("open", "--"), ("closed", "-")):
        res = result[label]
        for j in range(res["damping"].shape[1]):
            keep = res["frequency_hz"][:, j] < 60
            ax.plot(res["speeds"][keep], res["damping"][keep, j], style, color=f"C{j}", lw=1.2)
        ax.plot([], [], style, color="k", lw=1.2, label=f"{label} loop")
    ax.axhline(0, color="k", lw=0.6)
    for label, marker in (("open", "o"), ("closed", "s")):
        onset = result[label]["onset"]
        ax.plot(onset[0], 0, marker, color="k", mfc="none", ms=8, label=f"{label}-loop onset {onset[0]:.1f} m/s")
    ax.set_ylim(-0.05, 0.1)
    ax.set_xlabel("speed, m/s")
    ax.set_ylabel("damping ratio (modes below 60 Hz)")
    ax.legend(fontsize=8)
    if rows == 2:
        ax = axes[1, 0]
        for label in ("open", "closed"):
            run = result["nonlinear"][label]
            ax.plot(1e3 * run["time"], np.degrees(run["twist"]),
                    label=f"{label} loop ({result['rates'][label]:+.1f} 1/s)")
        ax.set_xlabel("time, ms")
        ax.set_ylabel("tip twist change, deg")
        ax.set_title(f"nonlinear, {result['nonlinear_speed']:.1f} m/s", fontsize=9)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
