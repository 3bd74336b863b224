"""The two conventions of the physical model: ``ares`` and ``consistent``.

``ares`` reproduces ARES's choices (SIGNAL_MODEL.md section 13, items 5-8), so that results
can be compared with published ARES runs; ``consistent`` fixes them. Each difference is one
field of :class:`Convention`:

=====================  ========================================  ==================================
field                  ``ares``                                  ``consistent``
=====================  ========================================  ==================================
``dfdz``               ARES's dF/dz: total derivative minus      total derivative of
                       once more the M_min boundary term         f_coll[z, M_min(z)]
                       (~0.87 x total)
``deposition``         f_heat = 0.15, f_ion = 0.3908 fixed       Shull & van Steenberg f(x_e)
                       (SvS85 at x_e = 0)                        with x_e of the bulk IGM
``ionisations``        (1 + f_ion)(E_X - E_HI)/E_HI = 49.7       1 + f_ion(x_e)(E_X - E_HI)/E_HI
                       per 500 eV photon                         (primary + secondary)
``bubble_neutral``     source term k (1 - Q)                     source term k (no (1 - Q))
``bubble_case``        case A, n_e = n_H Q                       case B, n_e = n_H (1 + y) Q
                                                                 (He I ionised with H)
``helium_particles``   n_tot = n_H (1 + x_e)                     n_tot = n_H (1 + y + x_e)
``xe_offset``          x_e(z_i) from the table, x_HII = x_e/     x_HII = x_e (hydrogen only)
                       (1 + y): x_e - x_HII fixed offset
``time``               t(z) of a matter-only universe            dt = -dz / [(1+z) H], with Lambda
``q_max``              Q stops at 0.999                          Q stops at 1
``hmf_recipe``         ARES's f_coll tables: CAMB to             full CAMB transfer function
                       k = ln 100 Mpc^-1 + Eisenstein-Hu,        (to 500 Mpc^-1) and CAMB's
                       hmf's 0.06 eV neutrino, growth            growth factor D(z) (1.5 %
                       integral with radiation                   higher at z = 20)
                       (:mod:`eorinfer.signal.ares_hmf`)
=====================  ========================================  ==================================

Both keep the local (no radiative transfer) backgrounds, S_alpha = 1, no Ly-alpha heating,
the 13.6-24.6 eV share 0.8188 of N_ion and ARES's H(z) without radiation.
"""

from __future__ import annotations

from dataclasses import dataclass

from eorinfer.errors import ConfigError

CONVENTIONS = ("ares", "consistent")


@dataclass(frozen=True)
class Convention:
    """Switches that distinguish ARES's implementation from the self-consistent one."""

    name: str
    dfdz: str  # "ares" or "total" (see HMFTables.dfcoll_dz)
    fixed_deposition: bool
    ares_ionisations: bool
    bubble_neutral: bool
    bubble_case_b: bool
    helium_particles: bool
    xe_offset: bool
    matter_only_time: bool
    q_max: float
    hmf_recipe: str = "full"  # one of eorinfer.signal.hmf.HMF_RECIPES


ARES = Convention("ares", "ares", True, True, True, False, False, True, True, 0.999, "ares")
CONSISTENT = Convention("consistent", "total", False, False, False, True, True, False, False,
                        1.0, "camb-growth")


def get_convention(name: str) -> Convention:
    """The :class:`Convention` called ``name`` (``ares`` or ``consistent``)."""
    if name == "ares":
        return ARES
    if name == "consistent":
        return CONSISTENT
    raise ConfigError("signal.convention", name, "one of " + ", ".join(CONVENTIONS))
