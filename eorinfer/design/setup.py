"""What a design optimises over: channels, layout, element, objective pixels and problems.

:func:`make_setup` is the one place that turns the channels, the ``[array]`` and ``[design]``
sections and an element pattern into the per-channel problems (Eq. fobj); the configuration
layer's :func:`eorinfer.pipeline.assemble_design.build_setup` resolves those from a
configuration for the design driver, benchmarks, tests and notebooks.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.config.design import ArrayConfig, DesignConfig
from eorinfer.design.antenna_fields import (
    MIRROR_RTOL,
    ChannelFields,
    build_field_problem,
    channel_fields,
    has_antenna_fields,
    mirror_asymmetry,
)
from eorinfer.design.layouts import Layout, make_layout
from eorinfer.design.objective import (
    ChannelProblem,
    PixelSet,
    build_problem,
    fold_quadrant,
    full_pixels,
)
from eorinfer.design.targets import make_target
from eorinfer.errors import ConfigError, InputError
from eorinfer.geometry import hemisphere

NORMALISATION = ("P~ = P / P(zenith) and the target = 1 at the zenith; f = sum_k Omega_k "
                 "(P~_k - P_hat_k)^2 over the upper hemisphere (sr)")


def _check_freqs(freq_mhz: FloatArray) -> FloatArray:
    f = np.atleast_1d(np.asarray(freq_mhz, float))
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ConfigError("freqs", f.tolist(), "channel frequencies > 0 MHz")
    return f


def _pixels(layout: Layout, element: Beam, freq_mhz: FloatArray,
            nside: int) -> tuple[PixelSet, bool]:
    """Objective pixels, folded to one quadrant when layout and element allow it exactly."""
    hemi = hemisphere(nside)
    if not (layout.kind in ("grid", "line") and layout.symmetric):
        return full_pixels(hemi.n, hemi.domega_sr), False
    probe = freq_mhz[[0, len(freq_mhz) // 2, -1]]
    n = hemi.n
    mirrors = [n * np.array([-1, 1, 1]), n * np.array([1, -1, 1])]
    g = element.power(probe, n)
    for m in mirrors:
        if not np.allclose(element.power(probe, m), g, rtol=1e-6, atol=1e-9 * g.max()):
            return full_pixels(hemi.n, hemi.domega_sr), False
    return fold_quadrant(hemi.n, hemi.domega_sr)[0], True


def channel_problem(layout: Layout, freq: float, pixels: PixelSet,
                    g2: FloatArray | ChannelFields, g2z: float,
                    target: FloatArray) -> ChannelProblem:
    """The problem of one channel (element power ``g2`` on the pixels, ``g2z`` at zenith).

    ``g2`` may instead be the antennas' complex fields of the channel
    (:class:`~eorinfer.design.antenna_fields.ChannelFields`, a field per antenna); ``g2z``
    is then unused.
    """
    if isinstance(g2, ChannelFields):
        return build_field_problem(layout, freq, pixels, g2, target)
    if not g2z > 0:
        raise InputError(f"design: the element power at the zenith is {g2z} at {freq} MHz; "
                         "the objective normalises to the zenith value and needs it > 0")
    return build_problem(layout, freq, pixels, g2, g2z, target)


@dataclass(frozen=True)
class DesignSetup:
    """Everything a design run optimises over (for benchmarks, tests and notebooks).

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_chan,)
    layout : Layout
    element : Beam
    pixels : PixelSet
    problems : list of ChannelProblem
        One per channel.
    folded : bool
        Whether the quadrant fold is used.
    g2 : ndarray, shape (n_chan, n_pix)
        Element power on the pixels.
    g2z : ndarray, shape (n_chan,)
        Element power at the zenith.
    target : ndarray, shape (n_pix,)
        Target pattern on the pixels.
    target_label : str
        Description of the target.
    fields : list of ChannelFields, optional
        A complex field per antenna on the pixels, one entry per channel (an element with
        ``per_antenna_fields``); ``g2`` / ``g2z`` are then the reference antenna's.
    patterns : dict, optional
        What the design records about the patterns (``settings()["element_patterns"]``).
    """

    freq_mhz: FloatArray
    layout: Layout
    element: Beam
    pixels: PixelSet
    problems: list
    folded: bool
    g2: FloatArray | None = None
    g2z: FloatArray | None = None
    target: FloatArray | None = None
    target_label: str = ""
    fields: list[ChannelFields] | None = None
    patterns: dict | None = None

    def job_args(self, i: int) -> tuple:
        """The picklable inputs of channel ``i``'s problem (for worker processes)."""
        g2 = self.g2[i] if self.fields is None else self.fields[i]
        return (self.layout, float(self.freq_mhz[i]), self.pixels, g2,
                float(self.g2z[i]), self.target)

    def settings(self) -> dict:
        """What the design product records about the setup."""
        return {"element": getattr(self.element, "label", type(self.element).__name__),
                "target": self.target_label, "normalisation": NORMALISATION,
                "n_free": self.layout.n_free, "n_pixels": len(self.pixels.omega),
                "quadrant_fold": self.folded,
                "element_patterns": self.patterns or {"per_antenna": False,
                                                      "text": "one pattern for every antenna"}}


def make_setup(freq_mhz: FloatArray, array: ArrayConfig, dcfg: DesignConfig,
               element: Beam | Callable[[], Beam]) -> DesignSetup:
    """Layout, pixels and per-channel problems of a design (no optimisation).

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_chan,)
        Channel frequencies, MHz (> 0).
    array : ArrayConfig
        The ``[array]`` section (the layout, :func:`~eorinfer.design.layouts.make_layout`).
    dcfg : DesignConfig
        The ``[design]`` section (``nside`` of the objective pixels and the target).
    element : Beam or callable
        The element pattern (e.g. :func:`eorinfer.design.element.design_element`), or a
        function of no arguments that builds it, called once the channels and the layout
        are checked (so their errors come first and a failing setup builds no element).

    Returns
    -------
    DesignSetup
    """
    freq = _check_freqs(freq_mhz)
    layout = make_layout(array)
    elem = element if isinstance(element, Beam) or not callable(element) else element()
    if has_antenna_fields(elem):
        return _field_setup(freq, layout, elem, dcfg)
    pixels, folded = _pixels(layout, elem, freq, dcfg.nside)
    g2 = elem.power(freq, pixels.n)
    g2z = elem.power(freq, np.array([[0.0, 0.0, 1.0]]))[:, 0]
    target_fn = make_target(dcfg)
    target = target_fn(pixels.n)
    problems = [channel_problem(layout, float(f), pixels, g2[i], float(g2z[i]), target)
                for i, f in enumerate(freq)]
    return DesignSetup(freq, layout, elem, pixels, problems, folded, g2, g2z, target,
                       target_fn.label)


def _field_pixels(layout: Layout, element: Beam, freq_mhz: FloatArray, nside: int
                  ) -> tuple[PixelSet, bool, dict]:
    """Pixels of a design with a field per antenna, folded when the beam is mirror symmetric."""
    hemi = hemisphere(nside)
    pixels = full_pixels(hemi.n, hemi.domega_sr)
    if not (layout.kind in ("grid", "line") and layout.symmetric):
        return pixels, False, {"mirror_asymmetry": None,
                               "mirror_text": "weights not mirror-tied (layout "
                                              f"{layout.kind!r}): full hemisphere"}
    probe = float(freq_mhz[len(freq_mhz) // 2])
    asym = mirror_asymmetry(element, layout, probe, hemi.n)
    if asym < MIRROR_RTOL:
        text = (f"the patterns respect the mirror symmetry (beam asymmetry {asym:.1e} at "
                f"{probe:g} MHz): quadrant fold")
        return fold_quadrant(hemi.n, hemi.domega_sr)[0], True, {"mirror_asymmetry": asym,
                                                                "mirror_text": text}
    text = (f"the patterns break the mirror symmetry (beam asymmetry {asym:.3g} of the peak "
            f"at {probe:g} MHz) that layout {layout.kind!r} imposes on the weights: the "
            "objective runs on the full hemisphere, the weights stay tied")
    return pixels, False, {"mirror_asymmetry": asym, "mirror_text": text}


def _field_setup(freq: FloatArray, layout: Layout, element: Beam,
                 dcfg: DesignConfig) -> DesignSetup:
    """:func:`make_setup` for an element with a complex field per antenna."""
    pixels, folded, mirror = _field_pixels(layout, element, freq, dcfg.nside)
    fields = channel_fields(element, layout.x_m, layout.y_m, freq, pixels.n)
    ref = [f.power_of(layout.reference) for f in fields]
    g2 = np.array([r[0] for r in ref])
    g2z = np.array([r[1] for r in ref])
    target_fn = make_target(dcfg)
    target = target_fn(pixels.n)
    problems = [channel_problem(layout, float(f), pixels, fields[i], float(g2z[i]), target)
                for i, f in enumerate(freq)]
    n_groups = int(fields[0].group_of.max()) + 1
    patterns = {"per_antenna": True, "n_distinct": n_groups, **mirror,
                "text": f"a complex field per antenna ({n_groups} distinct); "
                        + mirror["mirror_text"]}
    return DesignSetup(freq, layout, element, pixels, problems, folded, g2, g2z, target,
                       target_fn.label, fields=fields, patterns=patterns)
