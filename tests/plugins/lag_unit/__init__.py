"""A third-party unit for the tests: a first-order lag (physics, no orchestrator)."""
