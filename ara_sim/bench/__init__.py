"""Benchmarks of `ara-sim bench`: one module per area, each with `run(quick: bool) -> dict`.

Every benchmark reports its speed as a ratio against a peer or a limit measured in the same run,
never as an absolute that a test asserts.
"""

BENCHES = ("physics", "perception", "navigation", "route", "control", "jump", "link", "batch")
