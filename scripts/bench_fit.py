"""Benchmark of `deg fit tensile`: the time and quality of Ogden fits of 1 to 3 terms.

Data: SYNTHETIC, generated in this script (nothing measured): Ogden's 1972 three-term parameters for
Treloar's rubber (mu = 0.618, 0.00118, -0.00981 MPa; alpha = 1.3, 5.0, -2.0) in uniaxial, equibiaxial
and pure-shear tension, with 1 % noise; and the shipped synthetic VHB uniaxial data. Each fit runs with
the variable-projection starts (the fit's own) and, as the baseline in the same process, with starts
that ignore the data (a grid of exponents and every sign pattern, as before). Ends with one line:

    bench_fit: ogden3_joint_s=<s> baseline_s=<s> speedup=<x> rmse_ratio=<x>

Usage: python scripts/bench_fit.py [--baseline/--no-baseline]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from degcli.core.materials import Hyperelastic
from degcli.fit.data import read_columns
from degcli.fit.tensile import LoadCase, fit_load_cases

TRELOAR_LIKE = {"mu": np.array([0.618e6, 0.00118e6, -0.00981e6]), "alpha": np.array([1.3, 5.0, -2.0])}
GRIDS = {"uniaxial": np.linspace(1.05, 7.0, 25), "biaxial": np.linspace(1.05, 4.4, 17), "planar": np.linspace(1.05, 4.9, 14)}


def cases(names, noise=0.01, seed=0):
    m = Hyperelastic("ogden", TRELOAR_LIKE)
    rng = np.random.default_rng(seed)
    return [LoadCase(c, GRIDS[c], m.stress(GRIDS[c], c) * (1 + noise * rng.standard_normal(GRIDS[c].size)), 1.0, c)
            for c in names]


def timed(data, terms, data_starts=True):
    t0 = time.perf_counter()
    fit = fit_load_cases(data, "ogden", terms, relative=True, _data_starts=data_starts)
    return fit, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-baseline", action="store_true", help="skip the (slow) baseline fits")
    args = ap.parse_args(argv)
    shipped = Path(__file__).resolve().parents[1] / "configs" / "data" / "synthetic_vhb4910_uniaxial.csv"
    cols, _ = read_columns(shipped, {"stretch": "dimensionless", "stress": "pressure"})
    vhb = [LoadCase("uniaxial", cols["stretch"].values, cols["stress"].values, 1.0, shipped.name)]
    runs = [("VHB uniaxial (shipped, synthetic)", vhb), ("Treloar-like uniaxial", cases(["uniaxial"])),
            ("Treloar-like joint (uniaxial + biaxial + planar)", cases(["uniaxial", "biaxial", "planar"]))]
    last = None
    for label, data in runs:
        points = sum(c.stretch.size for c in data)
        for terms in (1, 2, 3):
            fit, t = timed(data, terms)
            line = f"{label}, {points} points, {terms} term(s): {t:.3f} s, RMSE {fit.rmse_Pa:.4g} Pa"
            if fit.fewer_terms is not None:
                line += f" (a term too many: {fit.fewer_terms.terms} terms suffice)"
            if not args.no_baseline:
                base, tb = timed(data, terms, data_starts=False)
                line += f"; baseline {tb:.3f} s, RMSE {base.rmse_Pa:.4g} Pa, speedup {tb / t:.1f}x"
                last = (t, tb, fit.rmse_Pa / base.rmse_Pa)
            else:
                last = (t, float("nan"), float("nan"))
            print(line)
    t, tb, ratio = last
    print(f"bench_fit: ogden3_joint_s={t:.3f} baseline_s={tb:.3f} speedup={tb / t:.1f} rmse_ratio={ratio:.4f}")


if __name__ == "__main__":
    main()
