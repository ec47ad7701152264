"""Localization: Bayes filters, grids, particles and the particle filter (book chapters 3-5).

Import from the submodules: :mod:`.bayes1d` (the 1-D discrete Bayes filter,
Alg. 1), :mod:`.grid` (2-D / 3-D histogram localization), :mod:`.fusion`
(sum, weighted and product fusion of sensor maps, Algs. 5-6, and the
arg-max estimates), :mod:`.particles`, :mod:`.motion`, :mod:`.estimates`.
"""
