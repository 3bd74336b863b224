"""Array design (preprocessing): layouts, antenna weights, baseline pruning, eta_max.

Its products are files (``design.nc``, see :mod:`eorinfer.products.design`) read by the
simulator's station beam and by the likelihood's noise model.
"""
