"""Products: the typed, versioned file formats that carry work from one step to the next.

============================  ==============================================================
module                        product
============================  ==============================================================
:mod:`.design`                the design product ``design.nc`` / ``design_pruned.nc``
:mod:`.spectrum`              the simulated drift-scan spectrum (``spectrum*.nc``)
:mod:`.observed`              the spectrum to fit and its noise contract (``data.nc``)
:mod:`.result`                one sampler run (:class:`~eorinfer.products.result.Result`)
:mod:`.result_io`             its netCDF (arviz InferenceData) format
============================  ==============================================================

This is the lowest layer above ``config`` and ``utils``: it imports no physics, inference or
sampler code, so every layer can read and write products.
"""
