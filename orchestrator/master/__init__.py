"""The master: slaves (FMUs and native units), connections and input approximation, the
coupling schemes (one module each in :mod:`orchestrator.master.schemes`, and their
registry), the exchange plan, the execution and its Python and compiled backends,
observers.

This layer knows nothing of the kite or the platform: it never imports a physics package.
"""
