"""Command line: ``aerowarp pazy`` runs the Pazy wing analysis on the built-in model;
``aerowarp static`` one static aeroelastic equilibrium; ``aerowarp flutter`` one wing's flutter
sweep; ``aerowarp gust`` one gust response; ``aerowarp lco`` a limit-cycle sweep in speed (up,
down or both); ``aerowarp plot STORE`` draws a map's store again (a flutter map's boundary, a
static map's curves, a gust batch's histories). The code here only parses arguments, calls the
library and reports; every computation lives in the library."""

from __future__ import annotations

import logging
import signal
import sys
import threading
import warnings
from pathlib import Path

import structures as st
import aerowarp

from ..exceptions import Interrupted
from ._args import Parser, UsageError, add_condition_arguments, check_out, count, fraction, positive
from .commands import add_gust_arguments, run_flutter, run_gust_cli, run_plot, run_static
from .lco import add_lco_parser, run_lco
from .pazy import run_pazy

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Run the ``aerowarp`` command line; returns the exit status.

    Parameters
    ----------
    argv : list of str or None
        The arguments (default ``sys.argv[1:]``).
    """
    parser = Parser(prog="aerowarp", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="log solver progress")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("pazy", help="the Pazy wing analysis on the built-in model")
    p.add_argument("--out", type=Path, default=Path("aerowarp-out"), help="output folder for plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--quick", action="store_true",
                   help="flutter study at 1, 3, 5, 7 deg only (into pazy_quick.zarr)")
    p.add_argument("--workers", type=count, default=None,
                   help="worker processes of the local Dask cluster (default one per core, or one per task "
                        "where the tasks outnumber the cores by at most half)")
    p.add_argument("--lco", action="store_true",
                   help="add the limit-cycle study at 3, 5, 7 deg (time marching: hours on a laptop CPU; "
                        "the default where a CUDA device is present)")
    p.add_argument("--no-lco", action="store_true", help="leave the limit-cycle study out, even on a GPU")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the maps on this Dask scheduler (tcp://host:8786) instead of a local cluster")
    p.add_argument("--device", default="cpu",
                   help='Warp device of the static and flutter maps and the gust run, "cpu" (default) or '
                        '"cuda:0" (the maps\' workers share it; the limit-cycle study takes a GPU by itself)')
    s = sub.add_parser("static", help="static aeroelastic equilibrium of one wing")
    add_condition_arguments(s, n_chord=16, n_span=60)
    f = sub.add_parser("flutter", help="flutter sweep of one wing (linearised, Krylov-reduced UVLM)")
    add_condition_arguments(f, n_chord=16, n_span=30, velocity=False)
    f.add_argument("--speeds", type=positive, nargs=3, default=[20.0, 90.0, 1.0],
                   metavar=("START", "STOP", "STEP"), help="speed sweep, m/s")
    f.add_argument("--straight", action="store_true",
                   help="linearise the undeformed wing once and rescale (no static deformation)")
    f.add_argument("--wake-chords", type=positive, default=10.0, help="wake length, chords")
    f.add_argument("--n-modes", type=count, default=16, help="structural modes")
    f.add_argument("--damping", type=fraction, default=0.0, help="modal structural damping ratio")
    f.add_argument("--max-frequency", type=positive, default=120.0, help="plot modes below this, Hz")
    f.add_argument("--no-progress", action="store_true", help="no progress bar")
    g = sub.add_parser("gust", help="nonlinear gust response of one wing")
    add_gust_arguments(g)
    add_lco_parser(sub)
    m = sub.add_parser("plot", help="plot a map's store again (flutter map, static map, gust batch)")
    m.add_argument("store", type=Path, help="the map's folder, e.g. aerowarp-out/pazy.zarr")
    m.add_argument("--out", type=Path, default=None, help="output folder (default: the store's folder)")
    args = parser.parse_args(argv)
    command = sub.choices[args.command]
    if args.verbose:
        logging.basicConfig(level=logging.INFO)
    if args.command == "plot" and args.out is None:
        args.out = args.store.parent
    check_out(command, args.out)
    run = {"pazy": lambda: run_pazy(args.out, progress=not args.no_progress, quick=args.quick,
                                    workers=args.workers, client=args.scheduler,
                                    lco=None if not (args.lco or args.no_lco) else args.lco,
                                    device=args.device),
           "static": lambda: run_static(args), "flutter": lambda: run_flutter(args),
           "gust": lambda: run_gust_cli(args), "lco": lambda: run_lco(args),
           "plot": lambda: run_plot(args)}[args.command]
    warnings.formatwarning = lambda message, category, *_: f"{command.prog}: {category.__name__}: {message}\n"
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        run()
    except UsageError as err:
        command.error(str(err))
    except Interrupted as err:
        print(f"{command.prog}: interrupted {err.where}; what was finished is in {args.out}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print(f"{command.prog}: interrupted", file=sys.stderr)
        return 130
    except (st.ConvergenceError, aerowarp.ConvergenceError) as err:
        if args.verbose:
            raise
        print(f"{command.prog}: {type(err).__name__}: {err}", file=sys.stderr)
        return 1
    except (ValueError, TypeError) as err:
        if args.verbose:
            raise
        command.error(str(err))
    finally:
        warnings.formatwarning = _formatwarning
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
    return 0


_formatwarning = warnings.formatwarning


def _terminate(signum, frame):
    """SIGTERM as Ctrl-C: the running command keeps what it finished."""
    raise KeyboardInterrupt


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
