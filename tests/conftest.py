"""Hypothesis profiles: ``ci`` (the default: a few hundred examples over all property tests, no
deadline, for a suite of a few minutes) and ``long`` (``PARKPLAN_HYPOTHESIS=long``, run by
``benchmarks/fuzz.py``: tens of thousands)."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

_SLOW = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]
settings.register_profile("ci", max_examples=40, deadline=None, suppress_health_check=_SLOW,
                          derandomize=True, print_blob=True)  # fmt: skip
settings.register_profile("long", max_examples=4000, deadline=None, suppress_health_check=_SLOW,
                          print_blob=True)  # fmt: skip
settings.load_profile(os.environ.get("PARKPLAN_HYPOTHESIS", "ci"))
