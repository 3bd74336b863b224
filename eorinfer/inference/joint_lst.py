"""LST-resolved joint fits: one 21 cm signal, the foreground of each LST bin its own.

A drift scan split into K LST bins sees K different foregrounds (the sky above the beam
changes with LST, and with it the beam-chromaticity structure of the spectrum) but one global
21 cm signal. The joint likelihood of the K bins, whose noise realisations are independent, is
the product of the per-bin likelihoods:

    ln L(phi, a_1, ..., a_K) = sum_k ln L_k(phi, a_k),

where phi are the 21 cm parameters (shared) and a_k the foreground coefficients of bin k.
With the foreground integrated out analytically in each bin
(:class:`~eorinfer.inference.marginal.MarginalLikelihood`, exact for linear families), the
bins' a_k are independent given phi, so the marginal likelihood factorises too:

    ln Z(phi) = sum_k ln Z_k(phi),

and the samplers explore phi alone whatever K is. Without the marginalisation
(:class:`~eorinfer.inference.likelihood.GaussianLikelihood` per bin) the parameters are
phi followed by every bin's coefficients, renamed ``<name>_lst<k>`` (``a0_lst0``, ...,
``a0_lst1``, ...) when K > 1.

Each call costs the sum of the K per-bin calls (linear in K; ``benchmarks/bench_joint_lst.py``).
With K = 1 the joint likelihood *is* its one bin: ``log_likelihood`` returns that bin's
value unchanged (bitwise), so a K = 1 fit equals the 24 h fit exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError


def lst_name(name: str, k: int) -> str:
    """The joint name of bin ``k``'s own parameter ``name`` (``a0`` -> ``a0_lst2``)."""
    return f"{name}_lst{k}"


class JointLSTLikelihood:
    """ln L of K LST bins sharing the 21 cm parameters: the sum of the per-bin ln L.

    Parameters
    ----------
    bins : sequence of likelihood
        One likelihood per LST bin (``param_names``, ``log_likelihood(theta)`` for (n,) and
        (m, n)), e.g. :class:`~eorinfer.inference.marginal.MarginalLikelihood` or
        :class:`~eorinfer.inference.likelihood.GaussianLikelihood`.
    shared : sequence of str, optional
        The parameters common to every bin (the 21 cm ones). Default: the parameters of the
        first bin that every bin has. Every other parameter of bin k is its own, renamed
        :func:`lst_name` (``<name>_lst<k>``) when K > 1.
    lst_hours : array_like, shape (K,), optional
        LST bin centres in hours (recorded only).

    Attributes
    ----------
    param_names : tuple of str
        The shared parameters (in the first bin's order), then bin 0's own, bin 1's own, ...
    n_bins : int
        K.
    bins : tuple
        The per-bin likelihoods.

    Raises
    ------
    ConfigError
        For no bins, or a shared parameter missing from a bin.
    """

    def __init__(self, bins: Sequence[Any], shared: Sequence[str] | None = None,
                 lst_hours: FloatArray | None = None) -> None:
        self.bins = tuple(bins)
        if not self.bins:
            raise ConfigError("likelihood.lst_bins", 0, "at least one LST bin")
        self.n_bins = len(self.bins)
        first = tuple(self.bins[0].param_names)
        if shared is None:
            shared = [n for n in first if all(n in b.param_names for b in self.bins)]
        shared_t = tuple(n for n in first if n in set(shared))
        for k, b in enumerate(self.bins):
            missing = [n for n in shared_t if n not in b.param_names]
            if missing or len(shared_t) != len(tuple(shared)):
                raise ConfigError("likelihood.lst_bins", f"bin {k}", "bins that all take "
                                  f"the shared parameters {', '.join(shared)}")
        names = list(shared_t)
        for k, b in enumerate(self.bins):
            own = [n for n in b.param_names if n not in shared_t]
            names += [lst_name(n, k) if self.n_bins > 1 else n for n in own]
        self.param_names: tuple[str, ...] = tuple(names)
        self.shared_names = shared_t
        pos = {n: i for i, n in enumerate(self.param_names)}
        self._index: list[np.ndarray | None] = []
        for k, b in enumerate(self.bins):
            idx = np.array([pos[n] if n in shared_t else
                            pos[lst_name(n, k) if self.n_bins > 1 else n]
                            for n in b.param_names], dtype=np.intp)
            same = idx.size == len(self.param_names) and bool(
                np.all(idx == np.arange(idx.size)))
            self._index.append(None if same else idx)
        self.lst_hours = None if lst_hours is None else np.asarray(lst_hours, float)
        self._one = self.bins[0].log_likelihood if (
            self.n_bins == 1 and self._index[0] is None) else None

    def log_likelihood(self, theta: FloatArray) -> FloatArray | float:
        """sum_k ln L_k, theta shape (n_param,) -> float or (B, n_param) -> (B,).

        With one bin taking theta as it is, that bin's value is returned unchanged.
        """
        if self._one is not None:
            return self._one(theta)  # type: ignore[no-any-return]
        th = np.asarray(theta, dtype=float)
        if th.ndim == 1:
            total = 0.0
            for like, idx in zip(self.bins, self._index, strict=True):
                total += float(like.log_likelihood(th if idx is None else th[idx]))
            return total if not math.isnan(total) else -math.inf
        out = np.zeros(th.shape[0])
        for like, idx in zip(self.bins, self._index, strict=True):
            out += np.asarray(like.log_likelihood(th if idx is None else th[:, idx]), float)
        return np.where(np.isnan(out), -np.inf, out)

    __call__ = log_likelihood

    def bin_log_likelihoods(self, theta: FloatArray) -> FloatArray:
        """ln L_k of every bin, theta (n_param,) -> (K,) or (B, n_param) -> (B, K)."""
        th = np.asarray(theta, dtype=float)
        cols = [np.asarray(like.log_likelihood(th if idx is None else th[..., idx]), float)
                for like, idx in zip(self.bins, self._index, strict=True)]
        return np.stack(cols, axis=-1)

    def bin_theta(self, theta: FloatArray, k: int) -> FloatArray:
        """The parameters of bin ``k`` (its own order) from joint ones, shape (..., n_k)."""
        th = np.asarray(theta, dtype=float)
        idx = self._index[k]
        return th if idx is None else th[..., idx]

    def conditional_foreground(self, phi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Every bin's coefficients given the 21 cm parameters (marginal bins only).

        Parameters
        ----------
        phi : ndarray, shape (n_param,)
            The joint parameters (the shared ones, for marginal bins).

        Returns
        -------
        mean : ndarray, shape (K m,)
            Bin 0's a*(phi), then bin 1's, ... (the order of the sampled joint problem's
            ``a<i>_lst<k>``).
        cov : ndarray, shape (K m, K m)
            Block diagonal: the bins' coefficients are independent given phi. K = 1 gives
            the bin's own pair unchanged.
        """
        parts = [b.conditional_foreground(self.bin_theta(phi, k))
                 for k, b in enumerate(self.bins)]
        if self.n_bins == 1:
            return parts[0]
        sizes = [p[0].size for p in parts]
        cov = np.zeros((sum(sizes), sum(sizes)))
        start = 0
        for (_, c), n in zip(parts, sizes, strict=True):
            cov[start:start + n, start:start + n] = c
            start += n
        return np.concatenate([p[0] for p in parts]), cov

    @property
    def importance_check(self) -> dict[str, Any]:
        """The per-bin importance checks (log-polynomial marginals), summarised.

        ``delta_ln_z``: the largest measured correction over the bins (nats), ``applied``:
        whether any bin applies it, ``per_bin``: each bin's check. Empty when no bin has one.
        """
        checks = [dict(getattr(b, "importance_check", {}) or {}) for b in self.bins]
        if not any(checks):
            return {}
        deltas = [float(c.get("delta_ln_z", math.nan)) for c in checks]
        finite = [abs(d) for d in deltas if math.isfinite(d)]
        return {"delta_ln_z": max(finite) if finite else math.nan,
                "tolerance": checks[0].get("tolerance", math.nan),
                "applied": any(bool(c.get("applied", False)) for c in checks),
                "per_bin": checks}
