"""Figures of docs/physical_model.md "CAMB tables and the no-camb fallback".

    python benchmarks/bench_camb_tables.py            # needs camb (pip install "eorinfer[camb]")

Prints: the shipped dark-ages table against CAMB between its nodes; the tanh and physical
defaults with the CAMB tables against the previous implementation (the built-in fallback,
``tables="builtin"``) over 40-200 MHz, with turning points, tau_e and z(Q = 0.5); f_coll
against ARES's table (SIGNAL_MODEL.md 4.2) and the signal shift when our f_coll is rescaled to
those six values (an emulation of ARES's table, the proxy for the ARES target); CAMB's own
linear growth against the package's D(z).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.interpolate import CubicSpline

from eorinfer.signal import camb_backend, recombination, tanh
from eorinfer.signal.cosmology import DEFAULT_COSMOLOGY as C
from eorinfer.signal.physical import PhysicalModel

NU = np.arange(40.0, 200.01, 0.1)
Z_ARES = np.array([6.0, 10, 15, 20, 25, 30])
FCOLL_ARES = np.array([9.41e-2, 2.112e-2, 2.104e-3, 1.267e-4, 4.59e-6, 9.97e-8])


def dark_ages_vs_camb() -> None:
    da = recombination.dark_ages_history(C)
    mid = 0.5 * (da.z_grid[1:] + da.z_grid[:-1])
    t_c, x_c = camb_backend.thermal_history(C, mid)
    for lo, hi in ((0.0, 60.0), (60.0, 200.0), (200.0, 1700.0)):
        m = (mid >= lo) & (mid <= hi)
        print(f"dark ages z {lo:g}-{hi:g}: max |table/CAMB - 1| T_gas "
              f"{np.max(np.abs(da.T_gas(mid[m]) / t_c[m] - 1)):.1e}, x_e "
              f"{np.max(np.abs(da.x_e(mid[m]) / x_c[m] - 1)):.1e}")
    old = recombination.dark_ages_history(C, source="builtin")
    z = np.array([10.0, 20, 30, 60, 200])
    print("fallback ODE / CAMB - 1 at z =", z, ": T_gas",
          np.round(old.T_gas(z) / da.T_gas(z) - 1, 5),
          "x_e", np.round(old.x_e(z) / da.x_e(z) - 1, 4))


def tanh_new_vs_previous() -> None:
    new = tanh.TanhModel()
    dtb_new = new(NU, new.theta_from())
    real = tanh.dark_ages_history
    tanh.dark_ages_history = lambda c, **kw: recombination.dark_ages_history(c, source="builtin")
    try:
        old = tanh.TanhModel()
        d = dtb_new - old(NU, old.theta_from())
    finally:
        tanh.dark_ages_history = real
    i = int(np.argmax(np.abs(d)))
    print(f"tanh defaults, CAMB - previous: max |d T_b| = {abs(d[i]):.3f} mK at {NU[i]:.1f} MHz")


def _summary(model: PhysicalModel) -> str:
    out = model.evaluate(NU)
    h = out.histories
    tp = " ".join(f"{k}=({v[0]:.2f} MHz, {v[1]:.2f} mK)" for k, v in out.turning_points.items()
                  if v is not None)
    return (f"{tp} tau_e={out.tau_e:.5f} z(Q=0.5)={np.interp(0.5, h['Q'], h['z']):.3f} "
            f"Q(6)={np.interp(6.0, h['z'][::-1], h['Q'][::-1]):.4f}")


class _RescaledFcoll:
    """HMF tables whose f_coll is multiplied by r(z) (a spline through ln r at Z_ARES)."""

    def __init__(self, tables: object, ln_ratio: CubicSpline) -> None:
        self._t, self._r = tables, ln_ratio

    def __getattr__(self, name: str) -> object:
        return getattr(self._t, name)

    def dfcoll_dz(self, z: np.ndarray, t_min: np.ndarray, kind: str = "total") -> np.ndarray:
        zc = np.clip(z, Z_ARES[0], Z_ARES[-1])
        r = np.exp(self._r(zc))
        dr = np.where((z > Z_ARES[0]) & (z < Z_ARES[-1]), r * self._r(zc, 1), 0.0)
        return r * self._t.dfcoll_dz(z, t_min, kind) + dr * self._t.fcoll(z, t_min)


def physical_new_vs_previous() -> None:
    for conv in ("ares", "consistent"):
        new, old = PhysicalModel(convention=conv), PhysicalModel(convention=conv,
                                                                 tables="builtin")
        d = new(NU, new.theta_from()) - old(NU, old.theta_from())
        i = int(np.argmax(np.abs(d)))
        print(f"[{conv}] CAMB tables:     {_summary(new)}")
        print(f"[{conv}] previous tables: {_summary(old)}")
        print(f"[{conv}] max |d T_b| = {abs(d[i]):.2f} mK at {NU[i]:.1f} MHz")
    for tables in ("camb", "builtin"):
        model = PhysicalModel(tables=tables)
        ours = model.sources.tables.fcoll(Z_ARES, 1e4)
        print(f"[{tables}] f_coll / ARES at z = {Z_ARES}: {np.round(ours / FCOLL_ARES, 4)}")
        base = model(NU, model.theta_from())
        tp0 = model.turning_points(model.theta_from())
        spline = CubicSpline(Z_ARES, np.log(FCOLL_ARES / ours))
        model.sources = dataclasses.replace(model.sources,
                                            tables=_RescaledFcoll(model.sources.tables, spline))
        model._cache = None
        emu = model(NU, model.theta_from())
        tp = model.turning_points(model.theta_from())
        i = int(np.argmax(np.abs(base - emu)))
        shift = ", ".join(f"{k} {tp0[k][0] - tp[k][0]:+.3f} MHz" for k in "BCD")
        print(f"[{tables}] ours - ARES-f_coll emulation: max |d T_b| = "
              f"{abs(base[i] - emu[i]):.2f} mK at {NU[i]:.1f} MHz; {shift}; tau_e "
              f"{model.tau_e(model.theta_from()):.5f}")


def growth_vs_camb() -> None:
    """CAMB's own total-matter growth sigma(R, z) / sigma(R, 0) against the package's D(z)."""
    import camb

    from eorinfer.signal import hmf

    pars = camb_backend.camb_params(C)
    pars.set_matter_power(redshifts=[30.0, 20.0, 10.0, 6.0, 0.0], kmax=100.0)
    res = camb.get_results(pars)
    radius = np.array([8.0 / C.h, 1.0, 0.1, 0.05])
    sig = np.asarray(res.get_sigmaR(radius, hubble_units=False))
    zs = np.asarray(res.transfer_redshifts, dtype=float)
    i0 = int(np.argmin(np.abs(zs)))
    growth = hmf.hmf_tables(C).growth
    for i, z in enumerate(zs):
        if i != i0:
            print(f"growth z = {z:g}: CAMB / ours - 1 at R = {radius.round(3)} Mpc: "
                  f"{np.round(sig[i] / sig[i0] / growth(z) - 1, 5)}")


def main() -> None:
    dark_ages_vs_camb()
    tanh_new_vs_previous()
    physical_new_vs_previous()
    growth_vs_camb()


if __name__ == "__main__":
    main()
