"""Paths the tests share: the TPCAP cases in ``../shared`` beside the checkout (absent in a user's clone)."""

from __future__ import annotations

from pathlib import Path

#: The 20 TPCAP cases (BSD-2 data), read from ``../shared`` and never copied into the repository.
TPCAP_DIR = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "tpcap"

#: The paper's pipeline (search, smoothing, the target tree's line) without the Reeds-Shepp shortcut
#: that the planner adds by default (parkplan.planning.shortcut): for tests of the stages before it.
from parkplan.planning.shortcut import ShortcutSettings  # noqa: E402

NO_SHORTCUT = ShortcutSettings(enabled=False)
