"""End-to-end pipeline and studies.

Modules: :mod:`~eorinfer.pipeline.run` (``eorinfer run``: the stages and their driver),
:mod:`~eorinfer.pipeline.stages` (stage runner and ``stages.json`` resume ledger),
:mod:`~eorinfer.pipeline.defaults` (the built-in default analysis),
:mod:`~eorinfer.pipeline.report` (the run report), :mod:`~eorinfer.pipeline.compare`
(``eorinfer compare``), :mod:`~eorinfer.pipeline.sbc` (``eorinfer sbc``) and
:mod:`~eorinfer.pipeline.tolerance` (``eorinfer tolerance``);
:mod:`~eorinfer.pipeline.assemble_design`, :mod:`~eorinfer.pipeline.assemble_noise` and
:mod:`~eorinfer.pipeline.assemble_simulate` turn a configuration into the sections and objects
the design side, the radiometer noise and the simulator take. Nothing is imported here.
"""
