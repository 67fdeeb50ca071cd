"""What the command line prints and plots: tables, the gust summary, a headless pyplot."""

from __future__ import annotations

import sys

import numpy as np


def pyplot():
    """matplotlib.pyplot on the Agg backend (the command line writes files, shows nothing)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_note(path, text: str | None) -> None:
    """Write ``text`` (what a partial result's files hold) to ``path``, or remove a note an
    earlier, interrupted run left there when ``text`` is None."""
    if text:
        path.write_text(text + "\n")
    elif path.exists():
        path.unlink()


def print_table(title: str, header: list[str], rows: list[list], out=None) -> None:
    out = out or sys.stdout
    widths = [max([len(str(h))] + [len(str(r[i])) for r in rows]) for i, h in enumerate(header)]
    print(f"\n{title}", file=out)
    print("  ".join(str(h).rjust(w) for h, w in zip(header, widths)), file=out)
    for r in rows:
        print("  ".join(str(c).rjust(w) for c, w in zip(r, widths)), file=out)
    if not rows:
        print("  (none)", file=out)


def summary_rows(hist) -> list[list[str]]:
    rows = []
    for name, values, unit, scale in (("tip z", hist.tip_displacement[:, 2], "mm", 1e3),
                                      ("lift", hist.lift, "N", 1.0),
                                      ("root shear", hist.root_shear, "N", 1.0),
                                      ("root bending", hist.root_bending_moment, "N m", 1.0)):
        inc = values - values[0]
        k = int(np.argmax(np.abs(inc)))
        rows.append([f"{name} ({unit})", f"{scale * values[0]:.4g}", f"{scale * inc[k]:+.4g}",
                     f"{hist.time[k]:.4f}", f"{100 * inc[k] / values[0]:+.2f}" if values[0] else "-"])
    return rows


def print_gust_summary(hist, title: str) -> None:
    header = ["quantity", "static", "peak change", "at t (s)", "change %"]
    rows = summary_rows(hist)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print(f"\n{title}")
    print("  ".join(h.rjust(w) for h, w in zip(header, widths)))
    for r in rows:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths)))
    t = hist.timings
    print(f"{hist.time.size - 1} output steps, dt {hist.dt:.3g} s, wake {hist.n_wake} rows, "
          f"{hist.steps_per_second:.1f} steps/s (aero {t['aero']:.1f} s, structure {t['structure']:.1f} s, "
          f"coupling {t['coupling']:.1f} s), mean passes {hist.subiterations[1:].mean():.2f}")
