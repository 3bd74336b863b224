"""The kernels of the closed-form absorption profiles (Gaussian, flattened Gaussian).

The optional compiled extension ``eorinfer.signal._profiles_c`` (``_profiles_c.c``, built by
setup.py when a C compiler is present) evaluates both profiles for one parameter vector or a
batch, writing or adding into an output array; without it (or with
``EORINFER_PURE_PYTHON=1``) the models' numpy code runs. The two agree to 1e-13 (libm against
numpy's exp / expm1; tests/signal/test_profiles_kernel.py).

:class:`ProfileAdder` is the models' ``dtb_adder``: the likelihood's in-place
``out += scale * delta T_b(theta)`` on a fixed frequency grid, with no input checks.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.utils.kernels import default_kernel, optional_extension, resolve_kernel

_profiles_c = optional_extension("eorinfer.signal._profiles_c")  # setup.py

C_AVAILABLE: bool = _profiles_c is not None
"""Whether the compiled kernel ``eorinfer.signal._profiles_c`` is importable."""

KERNEL: str = default_kernel(_profiles_c)
"""Default kernel of the Gaussian and flattened-Gaussian models: "c" when built, "numpy"
without it or when the environment sets ``EORINFER_PURE_PYTHON=1`` (read at import)."""

NumpyOne = Callable[[FloatArray, FloatArray, FloatArray, float], None]
"""``add(freq, theta, out, scale)`` of one vector in numpy: ``out += scale * delta T_b``."""


def resolve(kernel: str | None) -> str:
    """The kernel a profile model uses: ``kernel``, else :data:`KERNEL`; "c" needs the build."""
    return resolve_kernel(kernel, KERNEL, _profiles_c, "signal.kernel",
                          "eorinfer.signal._profiles_c")


def available(kernel: str) -> str:
    """``kernel``, or "numpy" where "c" is not built (for models unpickled elsewhere)."""
    return "numpy" if kernel == "c" and _profiles_c is None else kernel


def compiled(name: str) -> Callable[..., None]:
    """The compiled profile ``name`` ("gaussian" or "flattened"); the extension must be built.

    Its call is ``fn(freq, theta, out, scale=1.0, accumulate=False)``: freq (n,) float64
    C-contiguous, theta (4,) or (B, 4) float64, out (n,) or (B, n) C-contiguous.
    """
    return getattr(_profiles_c, name)


def evaluate_c(name: str, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
    """delta T_b [mK] of profile ``name`` with the compiled kernel, theta (B, 4) -> (B, n)."""
    freq = np.ascontiguousarray(freq_mhz, dtype=float)
    th = np.asarray(theta, dtype=float)
    out = np.empty((th.shape[0], freq.size))
    compiled(name)(freq, th, out)
    return out


def loglike_kernel(model: Any, freq_mhz: FloatArray, name: str
                   ) -> tuple[Callable[..., float], tuple[FloatArray]] | None:
    """``(fn, (freq,))`` of profile ``name``'s compiled fused ln L, or None (numpy kernel).

    See :mod:`eorinfer.signal.fused`.
    """
    # None in an extension built before the foreground moved into C (it had {name}_loglike)
    fn = getattr(_profiles_c, f"{name}_loglike_fg", None)
    if available(model.kernel) != "c" or fn is None:
        return None
    freq = np.ascontiguousarray(freq_mhz, dtype=float)
    model._check_freq(freq)
    return fn, (freq,)


class ProfileKernels:
    """Mixin of the profile models: the kernel choice, the adder and the fused ln L.

    A subclass sets ``profile`` ("gaussian" or "flattened", the compiled functions' name) and
    ``add_one`` (its numpy one-vector adder, a staticmethod), and calls
    :meth:`_compiled_dtb` first in its ``_dtb``.

    Parameters
    ----------
    kernel : {"c", "numpy"}, optional
        Evaluation kernel; None takes :data:`KERNEL` ("c" when the compiled extension is
        built).
    """

    profile: str
    add_one: NumpyOne

    def __init__(self, kernel: str | None = None) -> None:
        self.kernel = resolve(kernel)

    def __setstate__(self, state: dict[str, Any]) -> None:
        state["kernel"] = available(state.get("kernel", KERNEL))
        self.__dict__.update(state)

    def _compiled_dtb(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray | None:
        """delta T_b (B, n) with the compiled kernel, or None with numpy."""
        return evaluate_c(self.profile, freq_mhz, theta) if self.kernel == "c" else None

    def dtb_adder(self, freq_mhz: FloatArray) -> ProfileAdder:
        """An unchecked ``add(out, theta, scale)``: ``out += scale * delta T_b`` on a fixed grid.

        For the likelihood's hot loop (theta already bounded by the prior).

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.

        Returns
        -------
        ProfileAdder
            ``add(out, theta, scale)``, theta (4,) with out (n_freq,), or batched.
        """
        freq = np.asarray(freq_mhz, dtype=float)
        self._check_freq(freq)  # type: ignore[attr-defined]
        return ProfileAdder(self, freq, self.profile, type(self).add_one)

    def loglike_kernel(self, freq_mhz: FloatArray
                       ) -> tuple[Callable[..., float], tuple[FloatArray]] | None:
        """The compiled fused Gaussian ln L (:mod:`eorinfer.signal.fused`), or None."""
        return loglike_kernel(self, freq_mhz, self.profile)


class ProfileAdder:
    """``add(out, theta, scale)``: ``out += scale * delta T_b(theta)`` on a fixed grid.

    Parameters
    ----------
    model : SignalModel
        A Gaussian or flattened-Gaussian model (its ``kernel`` and ``_dtb`` are used).
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz (checked by the model).
    name : {"gaussian", "flattened"}
        The compiled profile.
    numpy_one : callable
        The model's numpy one-vector adder.
    """

    __slots__ = ("model", "freq", "_c", "_one")

    def __init__(self, model: Any, freq_mhz: FloatArray, name: str, numpy_one: NumpyOne
                 ) -> None:
        self.model = model
        self.freq = np.ascontiguousarray(freq_mhz, dtype=float)
        self._c = compiled(name) if available(model.kernel) == "c" else None
        self._one = numpy_one

    def __call__(self, out: FloatArray, theta: FloatArray, scale: float) -> None:
        """out (n_freq,) with theta (4,), or out (B, n_freq) with theta (B, 4)."""
        if self._c is not None:
            self._c(self.freq, theta, out, scale, True)
        elif theta.ndim == 1:
            self._one(self.freq, theta, out, scale)
        else:
            out += scale * self.model._dtb(self.freq, theta)

    def __reduce__(self) -> tuple[Any, tuple[FloatArray]]:
        return (self.model.dtb_adder, (self.freq,))
