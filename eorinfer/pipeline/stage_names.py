"""The stage names of ``eorinfer run``, shared by the driver and its pre-flight.

:mod:`eorinfer.pipeline.run` defines what each stage does;
:func:`eorinfer.pipeline.preflight.check_run` needs only which stages a run executes.
"""

from __future__ import annotations

#: Every stage, in the order a run executes them.
ALL_STAGES = ("design", "prune", "simulate", "inject", "fit", "report")

#: Stages of a run on a measured spectrum (``data.file`` set): nothing is designed,
#: simulated or injected.
MEASURED_STAGES = ("inject", "fit", "report")
