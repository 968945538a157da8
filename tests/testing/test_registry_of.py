"""``registry_of`` names a component class's distribution from what is installed, and sees a
distribution installed since its last call."""

from __future__ import annotations

import os
import sys

from tamp_core.testing.checks import _top_level_distributions


def _install(site, name: str) -> None:
    """A distribution ``name`` with one top-level package, as pip writes it."""
    info = site / f"{name}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (info / "top_level.txt").write_text(f"{name}_pkg\n")


def test_a_distribution_installed_since_the_last_call_is_seen(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "path", [str(tmp_path), *sys.path])
    assert "early_pkg" not in _top_level_distributions()
    _install(tmp_path, "early")
    os.utime(tmp_path, (1, 1))  # an mtime no earlier call has seen, whatever the clock's grain
    assert _top_level_distributions()["early_pkg"] == ["early"]
    assert _top_level_distributions() is _top_level_distributions()  # computed once per state
