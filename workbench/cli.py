"""Command line: ``python -m workbench reproduce`` (the main job) and friends.

Bad arguments print one line naming the argument and exit with status 2, never a traceback.
"""
from __future__ import annotations

import argparse
import sys
import time


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _orbit_table() -> str:
    import numpy as np

    from . import trajectory as tr
    from .orbit import ORBITS

    lines = ["| orbit | epoch (UTC) | φ(0), deg | altitude, km | nodal period, s | density, kg/m³ |",
             "|---|---|---|---|---|---|"]
    for name in ORBITS:
        sol = tr.propagate(name, 2 * 86400.0, 10.0)
        h = sol.altitude_km()
        rho = sol.density_kg_m3()
        nodes = sol.ascending_nodes_s()
        lines.append(f"| {name} | {sol.epoch_utc} | {np.degrees(sol.phi_rad()[0]):.3f} | "
                     f"{h.min():.1f} … {h.max():.1f} | {np.diff(nodes).mean():.2f} | "
                     f"{rho.min():.3e} … {rho.max():.3e} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = _Parser(prog="python -m workbench",
                     description="Micro-acceleration workbench (Ignatov & Sazonov, KIAM preprint 91, 2008).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("orbits", help="propagate orbits I and II over 2 days and print a summary table")
    sub.add_parser("reproduce", help="the main job (for now: the orbit summary)")
    args = parser.parse_args(argv)
    try:
        if args.command in ("orbits", "reproduce"):
            t0 = time.perf_counter()
            print("Propagating orbits I and II (2 days, EGM96 16×16 + GOST drag) …", flush=True)
            print(_orbit_table())
            print(f"done in {time.perf_counter() - t0:.1f} s")
    except (ValueError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0
