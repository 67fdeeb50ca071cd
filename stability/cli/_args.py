"""Command-line arguments shared by the ``aerowarp`` subcommands that run one wing."""

from __future__ import annotations

from pathlib import Path


def add_condition_arguments(parser, n_chord: int, n_span: int, velocity: bool = True) -> None:
    """The wing, the flight condition (``--velocity`` unless ``velocity=False``), the lattice,
    the device and the output folder."""
    parser.add_argument("--wing", choices=["pazy", "goland"], default="pazy")
    parser.add_argument("--skin", choices=["on", "off"], default="on", help="Pazy skin")
    parser.add_argument("--tip-mass", action="store_true", help="Pazy 10 g trailing-edge tip mass")
    if velocity:
        parser.add_argument("--velocity", type=float, required=True, help="free-stream speed, m/s")
    parser.add_argument("--density", type=float, default=1.225, help="air density, kg/m^3")
    parser.add_argument("--alpha", type=float, default=5.0, help="root pitch, deg")
    parser.add_argument("--gravity", action="store_true", help="gravity on (-z)")
    parser.add_argument("--n-chord", type=int, default=n_chord, help="chordwise panels")
    parser.add_argument("--n-span", type=int, default=n_span, help="spanwise panels")
    parser.add_argument("--device", default="cpu", help='Warp device, "cpu" or "cuda:0"')
    parser.add_argument("--out", type=Path, default=Path("aerowarp-out"), help="output folder")
