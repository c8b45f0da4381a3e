"""The units as the orchestrator knows them: adapters between the physics packages
(:mod:`kite_unit`, :mod:`platform_unit`, or a third-party one) and
:mod:`orchestrator.master`. Each unit has a spec (:mod:`orchestrator.units.spec`; the
builtin ones in ``kite.py``, ``platform.py``, ``winch.py``, ``mooring_spec.py``),
registered by an entry point and read by :mod:`orchestrator.units.registry`; the builtin
units' slaves are in ``builtin.py`` and ``mooring.py``.
"""
