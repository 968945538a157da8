"""Plugin discovery: entry points, the allow-list, autoload switch, broken and third-party plugins."""

from __future__ import annotations

import pytest

from tamp_core.errors import ComponentError
from tamp_core.plugins import load_registry
from tests.conftest import fake_distribution


def test_installed_components_are_registered_with_their_distribution():
    reg = load_registry()
    dist = {(e.role, e.name): e.distribution for e in reg.entries.values()}
    assert dist[("task_planner", "smt")] == "tamp-planner-smt"
    assert dist[("grounder", "sampling")] == "tamp-grounder-sampling"
    assert dist[("motion", "planar")] == "tamp-sim-planar"
    assert dist[("family", "op")] == "tamp-core"
    assert dist[("feedback", "block")] == "tamp-core"


def test_allow_list_loads_only_named_plugins(monkeypatch):
    monkeypatch.setenv("TAMP_PLUGINS", "smt,planar")
    reg = load_registry()
    assert reg.names("task_planner") == ["smt"] and reg.names("grounder") == []
    with pytest.raises(ComponentError, match=r"tamp-grounder-sampling .*pip install -e"):
        reg.get("grounder", "sampling")


def test_autoload_can_be_disabled(monkeypatch):
    monkeypatch.setenv("TAMP_DISABLE_PLUGIN_AUTOLOAD", "1")
    reg = load_registry()
    assert {e.distribution for e in reg.entries.values()} == {"tamp-core"}


def test_unknown_component_lists_what_is_installed():
    with pytest.raises(ComponentError, match="unknown grounder 'nope'; installed: .*sampling"):
        load_registry().get("grounder", "nope")


def test_broken_plugin_is_reported_not_fatal(tmp_path, monkeypatch):
    """A plugin that fails to import is named with its distribution; others still load."""
    fake_distribution(tmp_path, "tamp-grounder-opt", "broken_opt", "raise ImportError('no pyomo')")
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = load_registry()
    assert "tamp-grounder-opt" in [b.distribution for b in reg.broken]
    assert "smt" in reg.names("task_planner")
    with pytest.raises(
        ComponentError, match="tamp-grounder-opt, which failed to load: ImportError"
    ):
        reg.get("grounder", "aabb-mip")


def test_plugin_whose_hook_raises_is_reported_not_fatal(tmp_path, monkeypatch):
    """A plugin that imports its components lazily inside the hook fails there, not at load."""
    fake_distribution(
        tmp_path,
        "tamp-sim-lazy",
        "lazy_sim",
        """
        from tamp_core.hookspecs import hookimpl

        @hookimpl
        def tamp_components():
            from lazy_sim_missing import Backend
            return [Backend]
        """,
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = load_registry()
    broken = {b.distribution: b.error for b in reg.broken}
    assert "ModuleNotFoundError" in broken["tamp-sim-lazy"]
    assert "sampling" in reg.names("grounder")


def test_third_party_grounder_plugs_in_without_touching_the_core(tmp_path, monkeypatch):
    """A user's own distribution adds a grounder that a pipeline can name."""
    fake_distribution(
        tmp_path,
        "my-grounder",
        "my_grounder",
        """
        from tamp_core.hookspecs import hookimpl
        from tamp_grounder_sampling.sampler import SamplingGrounder

        class Mine(SamplingGrounder):
            name = "mine"

        @hookimpl
        def tamp_components():
            return [Mine]
        """,
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = load_registry()
    entry = reg.entries[("grounder", "mine")]
    assert entry.distribution == "my-grounder" and entry.version == "0.1"
