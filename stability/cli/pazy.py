"""The main job, ``aerowarp pazy``: the Pazy wing analysis on the built-in model (modes, bending
and torsion tests, deformed modes, static aeroelastic curves, the flutter study, a gust response),
tables on the terminal beside the published results, plots and CSVs in the output folder."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

import aerowarp
import structures as st

from .. import _reference
from ..cases import pazy
from ..flutter import FlutterResult, plot_root_locus, plot_vg
from ..maps import flutter_map, local_client, static_map
from ..structural import bending_test, deformed_modes, pazy_torsion_rod_length, torsion_test
from ..timedomain import TimeHistory, gust_response
from ._output import pyplot, print_gust_summary, print_table

MODE_COLUMNS = ["OOP1_Hz", "OOP2_Hz", "T1_Hz", "OOP3_Hz", "IP1_Hz"]


def pazy_modes(out_dir: Path) -> dict:
    """Unloaded modes of both skins beside the published frequencies."""
    refs = _reference.table("pazy_modes_unloaded")
    results = {}
    rows = []
    for skin in (True, False):
        beam = st.pazy_beam(skin=skin)
        m = st.modes(beam, None, n_modes=5)
        names = st.classify(beam, m)
        results[skin] = m.frequencies_hz
        tag = "on" if skin else "off"
        rows.append([f"aerowarp (skin {tag})", *[f"{f:.3f}" for f in m.frequencies_hz],
                     " ".join(names)])
        for ref in refs:
            if ref["skin"] == tag:
                rows.append([f"  {ref['source']}", *[ref[c] or "-" for c in MODE_COLUMNS], ""])
        nast = next(r for r in refs if r["skin"] == tag and r["source"] == "UM/NAST")
        diff = [100 * (f / float(nast[c]) - 1) for f, c in zip(m.frequencies_hz, MODE_COLUMNS)]
        rows.append(["  difference to UM/NAST, %", *[f"{d:+.2f}" for d in diff], ""])
    print_table("Pazy wing, unloaded natural frequencies (Hz), no gravity, clamped root",
                 ["model", "OOP1", "OOP2", "T1", "OOP3", "IP1", "our mode types"], rows)
    return results


def pazy_bending(out_dir: Path) -> dict:
    """The tip-mass bending test (mass at mid-chord, gravity), skin on."""
    beam = st.pazy_beam(skin=True)
    offset = (0.0, -(0.5 - st.pazy.ELASTIC_AXIS) * st.pazy.CHORD, 0.0)  # mid-chord, aft of the axis
    masses = np.concatenate([np.linspace(0.0, 1.0, 5), np.linspace(1.5, 3.5, 5)])
    test = bending_test(beam, masses, offset_B=offset, fit_up_to=1.0)
    rows = [[f"{m:.2f}", f"{100 * w:.2f}", f"{100 * (w - test.tip_displacement[0]):.2f}"]
            for m, w in zip(test.masses, test.tip_displacement)]
    print_table("Pazy bending test (skin on, tip mass at mid-chord, gravity)",
                 ["mass kg", "tip z cm", "z - z(0) cm"], rows)
    print(f"slope up to 1 kg: {100 * test.slope_m_per_kg:.2f} cm/kg "
          "(SHARPy -10.35 cm/kg, Technion experiment -10.98 cm/kg)")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(test.masses, 100 * (test.tip_displacement - test.tip_displacement[0]), "o-", label="aerowarp")
    mm = np.array([0.0, 1.0])
    ax.plot(mm, -10.35 * mm, "--", label="SHARPy slope -10.35 cm/kg")
    ax.plot(mm, -10.98 * mm, ":", label="experiment slope -10.98 cm/kg")
    ax.set_xlabel("tip mass (kg)")
    ax.set_ylabel("tip vertical displacement from self-weight (cm)")
    ax.set_title("Pazy wing bending test, skin on")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out_dir / "pazy_bending_test.png", dpi=120)
    plt.close(fig)
    return {"slope_cm_per_kg": 100 * test.slope_m_per_kg}


TORSION_MASSES = np.arange(0.0, 3.5 + 1e-9, 0.5)


def pazy_torsion(out_dir: Path, masses=TORSION_MASSES) -> dict:
    """The tip-mass torsion test (AePW3, Figs. 6-7 of the study), both skins of the main job's
    (pre-Pazy) wing: a mass on a rod aft of the tip's trailing edge (0.04 m skin off, 0.08 m skin
    on), gravity, beam only. A table, ``pazy_torsion_test.csv`` and ``pazy_torsion_test.png`` in
    ``out_dir``; returns the TorsionTest of each skin (key: skin)."""
    import csv

    tests = {skin: torsion_test(pazy(skin=skin), masses, pazy_torsion_rod_length(skin), fit_up_to=1.0)
             for skin in (True, False)}
    on, off = tests[True], tests[False]
    rows = [[f"{m:.2f}", f"{t_on:.3f}", f"{100 * w_on:.2f}", f"{t_off:.3f}", f"{100 * w_off:.2f}"]
            for m, t_on, w_on, t_off, w_off in zip(on.masses, on.tip_twist_deg, on.tip_displacement,
                                                   off.tip_twist_deg, off.tip_displacement)]
    print_table(f"Pazy torsion test (tip mass {100 * on.rod_length:g} cm aft of the trailing edge with the "
                f"skin on, {100 * off.rod_length:g} cm off; gravity; twist nose up)",
                ["mass kg", "on: twist deg", "on: tip z cm", "off: twist deg", "off: tip z cm"], rows)
    for tag, t in (("on", on), ("off", off)):
        print(f"skin {tag}, slopes up to {t.fit_up_to:g} kg: {t.slope_deg_per_kg:.3f} deg/kg, "
              f"{100 * t.slope_m_per_kg:.2f} cm/kg")
    with open(out_dir / "pazy_torsion_test.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["skin", "rod_length_m", "mass_kg", "tip_twist_deg", "tip_displacement_m"])
        for skin, t in tests.items():
            writer.writerows([["on" if skin else "off", f"{t.rod_length:g}", f"{m:g}", f"{a:.6f}", f"{w:.6f}"]
                              for m, a, w in zip(t.masses, t.tip_twist_deg, t.tip_displacement)])
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for skin, t in tests.items():
        label = f"skin {'on' if skin else 'off'}, rod {100 * t.rod_length:g} cm"
        axes[0].plot(t.masses, t.tip_twist_deg, "o-" if skin else "s-", label=label)
        axes[1].plot(t.masses, 100 * t.tip_displacement, "o-" if skin else "s-", label=label)
    axes[0].set_ylabel("tip twist, nose up (deg)")
    axes[1].set_ylabel("tip vertical displacement (cm)")
    for ax in axes:
        ax.set_xlabel("tip mass (kg)")
        ax.grid(True, alpha=0.3)
        ax.legend()
    axes[0].set_title("Pazy wing torsion test: tip twist")
    axes[1].set_title("tip vertical displacement (reference line)")
    fig.tight_layout()
    fig.savefig(out_dir / "pazy_torsion_test.png", dpi=120)
    plt.close(fig)
    return tests


def pazy_deformed_modes(out_dir: Path, n_load: int = 21) -> dict:
    """Frequencies against tip deflection under a tip follower force, both skins (seed Fig. 9)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    out = {}
    for ax, skin in zip(axes, (True, False)):
        beam = st.pazy_beam(skin=skin)
        d = deformed_modes(beam, np.linspace(0.0, 40.0, n_load), n_modes=5)
        span = float(beam.nodes[beam.tip_node, 1])
        out[skin] = d
        labels = []
        counts: dict[str, int] = {}
        for n in d.names:
            counts[n] = counts.get(n, 0) + 1
            labels.append(f"{n}{counts[n]}")
        for j, lab in enumerate(labels):
            ax.plot(100 * d.tip_displacement / span, d.frequencies_hz[:, j], "o-", ms=3, label=lab)
        ax.set_xlabel("tip vertical displacement (% span)")
        ax.set_title(f"skin {'on' if skin else 'off'}: tip follower force 0-40 N")
        ax.grid(True, alpha=0.3)
        rows = [[f"{100 * w / span:.1f}", *[f"{f:.2f}" for f in fr]]
                for w, fr in zip(d.tip_displacement[::4], d.frequencies_hz[::4])]
        print_table(f"Pazy deformed modes, skin {'on' if skin else 'off'} (Hz)", ["tip % span", *labels], rows)
    axes[0].set_ylabel("frequency (Hz)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out_dir / "pazy_deformed_modes.png", dpi=120)
    plt.close(fig)
    return out


STATIC_SPEEDS = [10.0, 20.0, 30.0, 40.0, 50.0, 55.0, 60.0, 70.0]


def pazy_static(out_dir: Path, progress: bool = True, client=None, workers: int | None = None,
                device: str | None = None) -> dict:
    """Tip deflection against speed at 5 and 7 deg for both skins (a static map into
    ``out_dir/pazy_static.zarr``; ``device``: the Warp device of its aerodynamics, None: the
    CPU), beside the published curves."""
    refs = _reference.table("pazy_static_aeroelastic_5deg")
    cols = [f"w_tip_m_at_{int(v)}ms" for v in STATIC_SPEEDS]
    wings = {"skin_on": pazy(skin=True), "skin_off": pazy(skin=False)}
    smap = static_map(wings, [7.0, 5.0], STATIC_SPEEDS, 1.225, store=out_dir / "pazy_static.zarr", client=client,
                      workers=workers, progress=progress, **_on(device))
    ds = smap.to_xarray()
    results = {(skin, alpha): ds["tip_displacement"].sel(wing=f"skin_{'on' if skin else 'off'}", alpha=alpha,
                                                         axis="z").values
               for skin in (True, False) for alpha in (5.0, 7.0)}
    for (w, a), text in smap.errors.items():
        print(f"static sweep {w}, {a:g} deg failed: {text.strip().splitlines()[-1]}")
    rows = []
    for skin in (True, False):
        tag = "on" if skin else "off"
        for alpha in (5.0, 7.0):
            rows.append([f"aerowarp skin {tag}", f"{alpha:g}", *[f"{w:.4f}" for w in results[(skin, alpha)]]])
        for ref in refs:
            if ref["skin"] == tag:
                rows.append([f"  {ref['source']}", ref["aoa_deg"], *[ref[c] or "-" for c in cols]])
    print_table("Pazy static aeroelastic tip displacement (m), rho 1.225, no gravity, M=16 N=60",
                 ["model", "alpha", *[f"{v:g} m/s" for v in STATIC_SPEEDS]], rows)
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    for ax, skin in zip(axes, (True, False)):
        tag = "on" if skin else "off"
        for alpha, style in ((5.0, "o-"), (7.0, "s-")):
            ax.plot(STATIC_SPEEDS, results[(skin, alpha)], style, label=f"aerowarp {alpha:g} deg")
        for ref, style in zip([r for r in refs if r["skin"] == tag], ["k--", "k:", "kx"]):
            vals = [(v, float(ref[c])) for v, c in zip(STATIC_SPEEDS, cols) if ref[c]]
            ax.plot(*zip(*vals), style, label=f"{ref['source']} {ref['aoa_deg']} deg")
        ax.set_xlabel("free-stream speed (m/s)")
        ax.set_title(f"Pazy wing, skin {tag}")
        ax.grid(True, alpha=0.3)
        ax.legend()
    axes[0].set_ylabel("tip vertical displacement (m)")
    fig.tight_layout()
    fig.savefig(out_dir / "pazy_static_aeroelastic.png", dpi=120)
    plt.close(fig)
    return results


FLUTTER_ANGLES = [0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
#: The angles of ``aerowarp pazy --quick``.
QUICK_ANGLES = [1.0, 3.0, 5.0, 7.0]
#: The flutter study's speeds, m/s (a coarse grid; each event refined to 0.05 m/s): the deformed
#: wings' and the straight wings' (the one with the trailing-edge mass goes unstable near 88 m/s).
FLUTTER_SPEEDS = (20.0, 80.0)
STRAIGHT_SPEEDS = (20.0, 100.0)
#: The study compares the bending-torsion branch; events of other modes are listed apart.
BENDING_TORSION_HZ = (0.0, 60.0)
#: The straight (undeformed) cases: their names in the store, skin and trailing-edge mass.
STRAIGHT_CASES = (("straight_skin_on", "on", "no"), ("straight_skin_off", "off", "no"),
                  ("straight_skin_on_te_mass", "on", "yes"))


def pazy_flutter_angles(angles=FLUTTER_ANGLES) -> dict:
    """The flutter study's root angles (deg) by wing name: both skins deformed at ``angles``,
    the largest first (the longest chains, so that the workers finish together), and the
    straight cases at 0 deg; a task each."""
    deformed = sorted(map(float, angles), reverse=True)
    names = ["skin_on", "skin_off", *(name for name, _, _ in STRAIGHT_CASES)]
    return {name: ([0.0] if name.startswith("straight") else deformed) for name in names}


def pazy_flutter_wings() -> dict:
    """The flutter study's wings by their names in the store (M = 16, N = 30): the two skins
    deformed, and the straight cases."""
    wings = {"skin_on": pazy(skin=True, n_span=30), "skin_off": pazy(skin=False, n_span=30)}
    for name, skin, te_mass in STRAIGHT_CASES:
        wings[name] = pazy(skin=skin == "on", tip_mass=te_mass == "yes", n_span=30)
    return wings


def pazy_flutter(out_dir: Path, angles=FLUTTER_ANGLES, speed_step: float = 4.0, progress: bool = True,
                 client=None, workers: int | None = None, store: Path | None = None, device: str | None = None):
    """The flutter study as one map (``stability.flutter_map``) into ``out_dir/pazy.zarr``:
    both skins deformed at ``angles`` over FLUTTER_SPEEDS, and the straight (undeformed) cases
    (both skins, and the skin-on wing with the trailing-edge mass) at 0 deg over
    STRAIGHT_SPEEDS; a coarse grid of ``speed_step``, each event refined to 0.05 m/s.
    Resumable: a rerun computes only what the store lacks. Then the tables, CSV and plots from
    the store (:func:`report_pazy_flutter`). ``device``: the Warp device of the linear models'
    aerodynamics (None: the CPU; a GPU is shared by the map's workers). Returns the FlutterMap."""
    wings = pazy_flutter_wings()
    per_wing = pazy_flutter_angles(angles)
    speeds = {name: np.arange(lo, hi + 1e-9, speed_step) for name, (lo, hi) in
              ((name, STRAIGHT_SPEEDS if name.startswith("straight") else FLUTTER_SPEEDS) for name in wings)}
    store = store or out_dir / "pazy.zarr"
    result = flutter_map(wings, per_wing, speeds, 1.225, store=store, client=client, workers=workers,
                         deformed={name: not name.startswith("straight") for name in wings}, progress=progress,
                         n_modes=16, **_on(device))
    report_pazy_flutter(result, out_dir)
    return result


def report_pazy_flutter(result, out_dir: Path) -> None:
    """Tables (against SHARPy), ``pazy_flutter_events.csv`` and the plots of the main job's
    flutter map, read from its store: the boundary, the V-g plot of the straight wing and of the
    skin-on wing at 5 deg, its root locus."""
    import csv

    plt = pyplot()
    ref = _reference.table("pazy_flutter_straight")
    rows = []
    for name, skin, te_mass in STRAIGHT_CASES:
        if result.status(name, 0.0) != "done":
            rows.append([name, result.status(name, 0.0), "-", "-", "-"])       # failed, missing, none
            continue
        res = FlutterResult.from_xarray(result.result(name, 0.0))
        sharpy = next((r for r in ref if r["skin"] == skin and r["te_mass"] == te_mass), None)
        rows.append([f"skin {skin}{', TE mass' if te_mass == 'yes' else ''}",
                     f"{res.flutter_speed:.2f}" if res.flutter_speed else "none",
                     f"{res.flutter_frequency_hz:.2f}" if res.flutter_frequency_hz else "-",
                     sharpy["flutter_speed_m_s"] if sharpy else "-", sharpy["flutter_frequency_Hz"] if sharpy else "-"])
        if name == "straight_skin_on":
            axes = plot_vg(res, max_frequency_hz=120.0)
            axes[0].set_title("Pazy straight wing, skin on (undeformed, 0 deg)")
            axes[0].figure.savefig(out_dir / "pazy_vg_straight.png", dpi=120)
            plt.close(axes[0].figure)
    print_table("Pazy straight (undeformed) wing flutter, M=16 N=30, 10-chord wake, 16 modes",
                ["case", "onset m/s", "freq Hz", "SHARPy m/s", "SHARPy Hz"], rows)

    span = st.pazy_beam().nodes[-1, 1]
    events, others = [], []
    deformed = [name for name in ("skin_on", "skin_off") if name in result.wings]
    for name in deformed:
        for alpha in sorted(result.angles_of(name)):
            if result.status(name, alpha) != "done":
                print(f"skin {name[5:]}, {alpha:g} deg: {result.status(name, alpha)}")
                continue
            res = FlutterResult.from_xarray(result.result(name, alpha))
            for e in res.onsets:
                # the study's comparison is of the bending-torsion branch (below 60 Hz); every
                # other event the model finds is listed apart, with its depth and certainty
                band = BENDING_TORSION_HZ[0] <= e.frequency_hz <= BENDING_TORSION_HZ[1]
                (events if band else others).append((name[5:], alpha, e, res))
            if name == "skin_on" and alpha == 5.0:
                axes = plot_vg(res, max_frequency_hz=120.0)
                axes[0].set_title("Pazy wing, skin on, 5 deg, deformed")
                axes[0].figure.savefig(out_dir / "pazy_vg_5deg.png", dpi=120)
                plt.close(axes[0].figure)
                ax = plot_root_locus(res, max_frequency_hz=120.0)
                ax.set_title("Pazy wing, skin on, 5 deg: root locus")
                ax.figure.savefig(out_dir / "pazy_root_locus_5deg.png", dpi=120)
                plt.close(ax.figure)
    table = [[f"skin {s}", f"{a:g}", e.kind + (" (uncertain)" if e.uncertain else ""),
              f"{e.speed:.2f}", f"{e.frequency_hz:.2f}", f"{e.tip_deflection:.4f}",
              f"{100 * e.tip_deflection / span:.1f}"] for s, a, e, _ in events]
    print_table("Pazy deformed-wing flutter events (bending-torsion modes below 60 Hz)",
                ["skin", "alpha", "event", "speed m/s", "freq Hz", "tip z m", "tip % span"], table)
    if others:
        def depth(e, res):
            """The mode's lowest damping ratio over the sweep, and its error estimate there."""
            d = res.damping[:, e.mode]
            i = int(np.nanargmin(d))
            err = np.nan if res.damping_error is None else res.damping_error[i, e.mode]
            return f"{d[i]:+.5f}", "-" if not np.isfinite(err) else f"{err:.1e}"

        print_table("Other events of the same sweeps (modes above 60 Hz; 'uncertain': within the "
                    "reduced model's error estimate)",
                    ["skin", "alpha", "event", "speed m/s", "freq Hz", "lowest damping", "its error"],
                    [[f"skin {s}", f"{a:g}", e.kind + (" (uncertain)" if e.uncertain else ""),
                      f"{e.speed:.2f}", f"{e.frequency_hz:.2f}", *depth(e, res)] for s, a, e, res in others])
    print("SHARPy (AePW3), skin on, 5 deg: onset at 43.0 m/s, 33.5 Hz")
    with open(out_dir / "pazy_flutter_events.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["skin", "alpha_deg", "kind", "speed_m_s", "frequency_Hz", "tip_deflection_m",
                         "tip_deflection_pct_span", "uncertain"])
        writer.writerows([[r[0].split()[1], r[1], e.kind, r[3], r[4], r[5], r[6], int(e.uncertain)]
                          for r, (_, _, e, _) in zip(table, events)])
    fig = result.plot(wings=deformed, band_hz=BENDING_TORSION_HZ)
    fig.axes[0].set_title("Pazy flutter boundary against root angle (modes below 60 Hz)")
    fig.savefig(out_dir / "pazy_flutter_boundary.png", dpi=120)
    plt.close(fig)
    print(f"flutter map: {result.store.resolve()} ({result.computed} task(s) computed; "
          f"plot it again with: aerowarp plot {result.store})")


def _on(device: str | None) -> dict:
    """The maps' ``device`` option: none for the CPU (so that a store made without it is the
    same map), else the device."""
    return {} if device in (None, "cpu") else {"device": device}


def run_pazy(out_dir: Path, progress: bool = True, quick: bool = False, workers: int | None = None,
             client=None, lco: bool | None = None, device: str | None = None) -> None:
    """The main job: the beam-only checks in this process, then the static curves and the
    flutter study as maps on one Dask cluster (``client``; default a LocalCluster of
    ``workers`` processes, one per core or one per flutter task, :func:`~stability.maps.local_client`),
    then the gust response, and the limit-cycle study
    (``lco``: True, False, or None for "where a CUDA device is present", on it). ``quick``: the
    flutter study at 1, 3, 5, 7 deg into ``pazy_quick.zarr``. ``device``: the Warp device of
    the maps' and the gust run's aerodynamics (None: the CPU)."""
    from contextlib import nullcontext

    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    parts: dict[str, float] = {}

    def timed(name, run, *args, **kwargs):
        t = time.perf_counter()
        out = run(*args, **kwargs)
        parts[name] = parts.get(name, 0.0) + time.perf_counter() - t
        return out

    print("aerowarp: Pazy wing analysis (built-in equivalent-beam model, Riso & Cesnik 2020 data)")
    for check in (pazy_modes, pazy_bending, pazy_torsion, pazy_deformed_modes):
        timed("beam checks", check, out_dir)
    t = time.perf_counter()
    tasks = sum(map(len, pazy_flutter_angles(QUICK_ANGLES if quick else FLUTTER_ANGLES).values()))
    with (nullcontext(client) if client is not None else local_client(workers, tasks)) as runner:
        parts["cluster start"] = time.perf_counter() - t
        timed("static map", pazy_static, out_dir, progress=progress, client=runner, device=device)
        if quick:
            timed("flutter map", pazy_flutter, out_dir, angles=QUICK_ANGLES, progress=progress,
                  client=runner, store=out_dir / "pazy_quick.zarr", device=device)
        else:
            timed("flutter map", pazy_flutter, out_dir, progress=progress, client=runner, device=device)
    timed("gust response", pazy_gust, out_dir, progress=progress, device=device or "cpu")
    cuda = aerowarp.cuda_device()
    if lco or (lco is None and cuda is not None):
        from .lco import pazy_lco

        timed("limit-cycle study", pazy_lco, out_dir, device=cuda or "cpu", progress=progress)
    elif lco is None:
        print("\nlimit-cycle study left out (no CUDA device; `aerowarp pazy --lco` runs it on the CPU)")
    print("\ntime by part: " + ", ".join(f"{name} {seconds:.1f} s" for name, seconds in parts.items()))
    print(f"\nplots and data written to {out_dir.resolve()}  ({time.perf_counter() - t0:.1f} s)")


def pazy_gust(out_dir, progress: bool = True, n_chord: int = 8, n_span: int = 30,
              wake_length_chords: float = 5.0, duration: float = 0.25, device: str = "cpu") -> TimeHistory:
    """The main job's gust case: the Pazy wing (skin on) at 30 m/s, 5 deg, a 1-cos gust 10 chords
    long of 1 % of the free stream, its front at the leading edge at t = 0; strong coupling,
    prescribed wake. Prints a table of the peak changes and writes ``pazy_gust_response.png``
    in ``out_dir``. The lattice defaults (M = 8, N = 30, 5-chord wake) keep it to minutes on a
    laptop CPU. Returns the TimeHistory."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    speed, alpha, chord = 30.0, 5.0, 0.1
    wing = pazy(skin=True, n_chord=n_chord, n_span=n_span, wake_length_chords=wake_length_chords)
    gust = aerowarp.OneMinusCosineGust(length=10 * chord, amplitude=0.01 * speed, x0=-wing.elastic_axis * chord)
    hist = gust_response(wing, speed, 1.225, alpha, gust, duration, device=device, progress=progress)
    print_gust_summary(hist, f"Pazy gust response: {speed:g} m/s, {alpha:g} deg, 1-cos {10:g} chords, "
                         f"{0.01 * speed:g} m/s, M={n_chord} N={n_span}")
    fig = hist.plot()
    path = out / "pazy_gust_response.png"
    fig.savefig(path, dpi=120)
    pyplot().close(fig)
    print(f"plot: {path.resolve()}")
    return hist
