"""ARES's f_coll table recipe against the hmf package and ARES's own table (issue #13).

Needs camb, and hmf for the hmf columns (``pip install hmf``; not a package dependency).
Prints

1. sigma(M) and D(z) of ``hmf.MassFunction`` run with ARES's settings
   (ares.physics.HaloMassFunction: CAMB kmax = ln 100 Mpc^-1, k_per_logint 11, EH
   continuation, dlna 2e-6, lnk -20..10 by 0.01, ST, top-hat), and with each of the two recipe
   differences switched off, as ratios to the package's full CAMB table;
2. f_coll(z, T_min = 1e4 K) / ARES's table for hmf, the package's ``ares`` recipe and its
   full recipe;
3. the ``ares`` and ``consistent`` default turning points with each recipe, and the largest
   change of delta T_b over 40-200 MHz.

    python benchmarks/bench_ares_hmf.py
"""

import dataclasses
import warnings

import numpy as np

from eorinfer.signal import hmf
from eorinfer.signal.cosmology import DEFAULT_COSMOLOGY as C
from eorinfer.signal.physical import PhysicalModel
from eorinfer.signal.physical.conventions import ARES, CONSISTENT

FCOLL_ARES = {6: 9.41e-2, 10: 2.112e-2, 15: 2.104e-3, 20: 1.267e-4, 25: 4.59e-6, 30: 9.97e-8}
MASSES = (1e5, 1e6, 1e7, 1e8, 1e9, 1e10)


def hmf_run(kmax, mnu):
    """hmf's MassFunction as ARES builds it (kmax [Mpc^-1] and the neutrino mass varied)."""
    import camb
    from astropy.cosmology import FlatLambdaCDM
    from hmf import MassFunction

    params = camb.CAMBparams()
    params.set_matter_power(kmax=kmax, k_per_logint=11)
    cosmo = FlatLambdaCDM(H0=100 * C.h, Om0=C.omega_m, Ob0=C.omega_b, Tcmb0=2.7255,
                          Neff=3.046, m_nu=[0.0, 0.0, mnu])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return MassFunction(Mmin=4, Mmax=18, dlog10m=0.01, z=0.0, hmf_model="ST",
                            cosmo_model=cosmo, growth_params={"dlna": 2e-6},
                            sigma_8=C.sigma8, n=C.ns, transfer_model="CAMB",
                            transfer_params={"camb_params": params,
                                             "extrapolate_with_eh": True},
                            dlnk=1e-2, lnk_min=-20.0, lnk_max=10.0)


def hmf_part(full):
    try:
        import hmf as _  # noqa: F401
    except ImportError:
        print("hmf is not installed: hmf columns skipped (pip install hmf)")
        return None
    print("1. hmf / package full recipe: sigma(M) at 1e5..1e10 M_sun | D(z) at z = 10, 20, 30")
    ares_mf = None
    for label, kmax, mnu in (("ARES's settings", np.log(100.0), 0.06),
                             ("  CAMB k_max = 500 Mpc^-1", 500.0, 0.06),
                             ("  massless neutrinos", np.log(100.0), 0.0),
                             ("  both off", 500.0, 0.0)):
        mf = hmf_run(kmax, mnu)
        mass = mf.m / C.h
        sig = [float(np.interp(np.log(m), np.log(mass), mf.sigma) / full.sigma(m))
               for m in MASSES]
        grow = []
        for z in (10.0, 20.0, 30.0):
            mf.update(z=z)
            grow.append(mf.growth_factor / float(full.growth(z)))
        print(f"   {label:28s}" + " ".join(f"{v:.5f}" for v in sig) + " | "
              + " ".join(f"{v:.5f}" for v in grow))
        if ares_mf is None:
            ares_mf = mf
    return ares_mf


def main():
    full, ares = hmf.hmf_tables(C), hmf.hmf_tables(C, recipe="ares")
    ares_mf = hmf_part(full)
    print("2. f_coll(z, 1e4 K) / ARES's table     z:  "
          + "  ".join(f"{z:>6}" for z in FCOLL_ARES))
    rows = {"package, ares recipe": lambda z: float(ares.fcoll(z, 1e4)),
            "package, full recipe": lambda z: float(full.fcoll(z, 1e4))}
    if ares_mf is not None:
        mean0 = C.omega_m * ares_mf.cosmo.critical_density0.to("Msun/Mpc3").value

        def from_hmf(z):
            ares_mf.update(z=z)
            fc = ares_mf.rho_gtm * C.h**2 / mean0
            with np.errstate(divide="ignore"):  # f_coll = 0 at the top of the mass grid
                lnf = np.log(fc)
            return float(np.exp(np.interp(np.log(hmf.m_min(1e4, z, C)),
                                          np.log(ares_mf.m / C.h), lnf)))

        rows = {"hmf with ARES's settings": from_hmf, **rows}
    for label, fn in rows.items():
        print(f"   {label:36s}" + "  ".join(f"{fn(z) / v:6.4f}" for z, v in FCOLL_ARES.items()))
    print("3. default turning points (MHz, mK), tau_e; largest |delta T_b change| 40-200 MHz")
    nu = np.linspace(40.0, 200.0, 1601)
    for base, other in ((ARES, "full"), (CONSISTENT, "full")):
        out = {}
        for conv in (base, dataclasses.replace(base, hmf_recipe=other)):
            m = PhysicalModel(convention=conv)
            o = m.evaluate(nu)
            out[conv.hmf_recipe] = o.dtb_mk
            tp = {k: (round(v[0], 2), round(v[1], 2)) for k, v in o.turning_points.items() if v}
            print(f"   {base.name:10s} recipe {conv.hmf_recipe:12s} {tp} tau_e {o.tau_e:.4f}")
        d = out[base.hmf_recipe] - out[other]
        i = int(np.argmax(np.abs(d)))
        print(f"   {base.name:10s} {base.hmf_recipe} - {other}: {abs(d[i]):.3f} mK at "
              f"{nu[i]:.1f} MHz")


if __name__ == "__main__":
    main()
