"""Plugin discovery: entry points, the allow-list, autoload switch, broken and third-party plugins."""

from __future__ import annotations

import sys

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
    with pytest.raises(ComponentError) as err:
        reg.get("grounder", "sampling")
    assert str(err.value).endswith(
        "grounder 'sampling' comes from tamp-grounder-sampling: TAMP_PLUGINS=smt,planar leaves "
        "out its entry point 'sampling': use TAMP_PLUGINS=smt,planar,sampling, or unset "
        "TAMP_PLUGINS"
    )


def test_an_unknown_name_under_the_allow_list_says_what_is_left_out(monkeypatch):
    """Not "none installed": which entry points the allow-list skipped, and how to load one."""
    monkeypatch.setenv("TAMP_PLUGINS", "smt,planar")
    with pytest.raises(ComponentError) as err:
        load_registry().get("grounder", "grid")
    message = str(err.value)
    assert "none installed" not in message
    assert "unknown grounder 'grid'; loaded: none; TAMP_PLUGINS=smt,planar leaves out" in message
    assert "sampling (tamp-grounder-sampling)" in message
    assert message.endswith("add the one that provides it to TAMP_PLUGINS, or unset TAMP_PLUGINS")


def test_autoload_can_be_disabled(monkeypatch):
    monkeypatch.setenv("TAMP_DISABLE_PLUGIN_AUTOLOAD", "1")
    reg = load_registry()
    assert {e.distribution for e in reg.entries.values()} == {"tamp-core"}


def test_a_shipped_component_not_installed_says_how_to_install_it():
    from tamp_core import builtin
    from tamp_core.plugins import Registry

    reg = Registry()
    for cls in builtin.tamp_components():
        reg.add(cls, "tamp-core", "0.1.0", "core")
    with pytest.raises(ComponentError) as err:
        reg.get("grounder", "aabb-mip")
    assert str(err.value).endswith(
        "grounder 'aabb-mip' is not installed: it is provided by tamp-grounder-opt "
        "(pip install -e plugins/grounders/optimization)"
    )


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


def _load_with(monkeypatch, tmp_path, *dists: tuple[str, str, str]):
    """The registry with fake distributions ``(name, module, source)`` installed."""
    for name, module, source in dists:
        fake_distribution(tmp_path, name, module, source)
        monkeypatch.delitem(sys.modules, module, raising=False)  # a fresh import of each
    monkeypatch.syspath_prepend(str(tmp_path))
    return load_registry()


def test_a_failed_third_party_import_is_named_when_its_component_is_asked_for(
    tmp_path, monkeypatch
):
    reg = _load_with(monkeypatch, tmp_path, ("tamp-lattice", "lattice", "import numpyy\n"))
    with pytest.raises(ComponentError) as err:
        reg.get("grounder", "lattice")
    assert (
        "plugins that failed to load, which may provide it: 'lattice' of tamp-lattice: "
        "ModuleNotFoundError: No module named 'numpyy'"
    ) in str(err.value)


BAD_COMPONENTS = """
from tamp_core.hookspecs import hookimpl
from tamp_core.roles import Grounder
from tamp_grounder_sampling.sampler import SamplingGrounder


class Nameless(SamplingGrounder):
    pass


Nameless.name = None


class NotARole:
    name = "not-a-role"


class BadName(SamplingGrounder):
    name = "my:grounder"


class BadOptions(SamplingGrounder):
    name = "bad-options"
    Options = dict


class Fine(SamplingGrounder):
    name = "fine"


@hookimpl
def tamp_components():
    return [Nameless, Grounder, NotARole, BadName, BadOptions, "sampling", Fine]
"""


def test_bad_components_are_reported_by_name_and_the_rest_still_loads(tmp_path, monkeypatch):
    reg = _load_with(monkeypatch, tmp_path, ("tamp-bad", "bad", BAD_COMPONENTS))
    errors = [b.error for b in reg.broken if b.distribution == "tamp-bad"]
    assert all(e.startswith("component ") for e in errors)
    assert [e.split(" ", 2)[1] for e in errors[:5]] == [
        "bad.Nameless",
        "tamp_core.roles.Grounder",
        "bad.NotARole",
        "bad.BadName.name",
        "bad.BadOptions.Options",
    ]
    assert "has no name: set the class attribute name = '...' (grounder)" in errors[0]
    assert "is abstract: it does not implement ground" in errors[1]
    assert "subclasses none of the roles" in errors[2]
    assert "is not a component name" in errors[3]
    assert "not a pydantic model" in errors[4]
    assert errors[5] == "component 'sampling' is not a class"
    assert reg.entries[("grounder", "fine")].distribution == "tamp-bad"
    assert reg.entries[("grounder", "sampling")].distribution == "tamp-grounder-sampling"


@pytest.mark.parametrize(
    ("returned", "error"),
    [
        ('"sampling"', "tamp_components() returned a str, expected a list of component classes"),
        ("{}", "tamp_components() returned a dict, expected a list of component classes"),
        ("None", "tamp_components() returned a NoneType, expected a list of component classes"),
    ],
)
def test_a_hook_returning_no_list_is_a_broken_plugin(tmp_path, monkeypatch, returned, error):
    source = f"""
from tamp_core.hookspecs import hookimpl

@hookimpl
def tamp_components():
    return {returned}
"""
    reg = _load_with(monkeypatch, tmp_path, ("tamp-odd", "odd", source))
    assert [(b.entry_point, b.error) for b in reg.broken] == [("odd", error)]
    assert "smt" in reg.names("task_planner")


def test_a_module_without_the_hook_is_a_broken_plugin(tmp_path, monkeypatch):
    reg = _load_with(monkeypatch, tmp_path, ("tamp-empty", "empty", "x = 1\n"))
    assert [b.error for b in reg.broken] == ["provides no tamp_components() hook"]


def _grounder_plugin(name: str, extra: str = "") -> str:
    return f"""
from tamp_core.hookspecs import hookimpl
from tamp_grounder_sampling.sampler import SamplingGrounder
{extra}

class Mine(SamplingGrounder):
    name = {name!r}


@hookimpl
def tamp_components():
    return [Mine]
"""


@pytest.mark.parametrize("first", ["aaa-grounders", "zzz-grounders"])
def test_a_third_party_component_never_shadows_a_shipped_name(tmp_path, monkeypatch, first):
    """Whatever the order of distributions, 'sampling' means tamp-grounder-sampling's; the
    other is reachable as 'distribution:sampling', and the clash is reported."""
    reg = _load_with(monkeypatch, tmp_path, (first, "mine", _grounder_plugin("sampling")))
    assert reg.entry("grounder", "sampling").distribution == "tamp-grounder-sampling"
    theirs = reg.entry("grounder", f"{first}:sampling")
    assert theirs.distribution == first and theirs.cls.__module__ == "mine"
    assert reg.entry("grounder", "tamp-grounder-sampling:sampling").cls.__module__ == (
        "tamp_grounder_sampling.sampler"
    )
    [clash] = reg.clashes
    assert str(clash) == (
        f"grounder 'sampling' of {first} clashes with the shipped one of tamp-grounder-sampling, "
        f"which the name means; name the other '{first}:sampling'"
    )


def test_a_misspelt_name_gets_a_did_you_mean():
    with pytest.raises(ComponentError) as err:
        load_registry().get("grounder", "samplng")
    assert "unknown grounder 'samplng' (did you mean 'sampling'?); installed: " in str(err.value)
    with pytest.raises(ComponentError) as err:
        load_registry().get("grounder", "nope")  # nothing close: no guess
    assert "did you mean" not in str(err.value)


def test_an_unknown_name_lists_the_clashing_names_and_suggests_them_qualified(
    tmp_path, monkeypatch
):
    """Two distributions provide 'nearest': the bare name means neither, so it is not among
    the installed names; the message lists both qualified, and a typo of it suggests both."""
    reg = _load_with(
        monkeypatch,
        tmp_path,
        ("aaa-grounders", "near_a", _grounder_plugin("nearest")),
        ("zzz-grounders", "near_z", _grounder_plugin("nearest")),
    )
    with pytest.raises(ComponentError) as err:
        reg.get("grounder", "neerest")
    message = str(err.value)
    assert (
        "unknown grounder 'neerest' (did you mean 'aaa-grounders:nearest' or "
        "'zzz-grounders:nearest'?); installed: aabb-mip, circle-miqcp, grid, sampling; named "
        "with their distribution only, as more than one provides them: "
        "'aaa-grounders:nearest', 'zzz-grounders:nearest'"
    ) in message


def test_a_shipped_name_stays_reserved_when_its_plugin_is_missing(tmp_path, monkeypatch):
    monkeypatch.setenv("TAMP_PLUGINS", "smt,planar,mine")
    reg = _load_with(monkeypatch, tmp_path, ("my-grounders", "mine", _grounder_plugin("sampling")))
    with pytest.raises(ComponentError) as err:
        reg.get("grounder", "sampling")
    assert "comes from tamp-grounder-sampling" in str(err.value)
    assert str(err.value).endswith("; installed under that name: 'my-grounders:sampling'")


def test_two_third_party_components_of_one_name_must_be_qualified(tmp_path, monkeypatch):
    a = ("tamp-a", "a_mesh", _grounder_plugin("mesh"))
    b = ("tamp-b", "b_mesh", _grounder_plugin("mesh"))
    reg = _load_with(monkeypatch, tmp_path, a, b)
    with pytest.raises(ComponentError) as err:
        reg.get("grounder", "mesh")
    assert str(err.value).endswith(
        "grounder 'mesh' is provided by tamp-a and tamp-b: a pipeline must name one, "
        "'tamp-a:mesh' or 'tamp-b:mesh'"
    )
    assert reg.entry("grounder", "tamp-b:mesh").cls.__module__ == "b_mesh"
    assert reg.entry("grounder", "Tamp_A:mesh").cls.__module__ == "a_mesh"


def test_one_distribution_naming_two_components_alike_is_broken(tmp_path, monkeypatch):
    source = _grounder_plugin("twice") + "\n\nclass Again(Mine):\n    pass\n"
    source = source.replace("return [Mine]", "return [Mine, Again]")
    reg = _load_with(monkeypatch, tmp_path, ("tamp-twice", "twice", source))
    assert reg.entry("grounder", "twice").cls.__name__ == "Mine"
    [broken] = reg.broken
    assert "tamp-twice already provides a grounder named 'twice' (twice.Mine)" in broken.error


@pytest.mark.parametrize(
    ("declared", "loads"),
    [("1.0", True), ("1.99", False), ("2.0", False), ("0.9", False), ("one", False), (1, False)],
)
def test_the_declared_plugin_api_is_checked_when_a_plugin_loads(
    tmp_path, monkeypatch, declared, loads
):
    source = _grounder_plugin("versioned", f"TAMP_PLUGIN_API = {declared!r}")
    reg = _load_with(monkeypatch, tmp_path, ("tamp-versioned", "versioned", source))
    assert (("grounder", "versioned") in reg.entries) == loads
    if not loads:
        [broken] = reg.broken
        assert "TAMP_PLUGIN_API" in broken.error or "written for plugin API" in broken.error


def test_a_qualified_name_that_matches_nothing_says_what_there_is(registry):
    with pytest.raises(
        ComponentError,
        match="tamp-grounder-sampling provides no grounder 'x' "
        r"\(its grounders: sampling\)",
    ):
        registry.get("grounder", "tamp-grounder-sampling:x")
    with pytest.raises(ComponentError, match="no distribution 'nope' with components"):
        registry.get("grounder", "nope:sampling")


def test_the_order_of_loading_is_the_same_on_every_run(tmp_path):
    """Broken plugins and clashes come out in one order whatever the process's hash seed."""
    import os
    import subprocess

    for dist, module in (("tamp-b", "b_x"), ("tamp-a", "a_x"), ("tamp-c", "c_x")):
        fake_distribution(
            tmp_path, dist, module, _grounder_plugin("x") + "\nimport nope\n" * (module == "c_x")
        )
    code = (
        "from tamp_core.plugins import load_registry; r = load_registry(); "
        "print([str(c) for c in r.clashes], [b.entry_point for b in r.broken])"
    )
    outs = set()
    for seed in ("1", "2", "3"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(tmp_path)}
        outs.add(
            subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            ).stdout
        )
    assert len(outs) == 1, outs


def _tamp(capsys, *argv) -> tuple[int, str, str]:
    from tamp_core.cli import main

    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_tamp_plugins_shows_entry_points(capsys):
    code, out, _ = _tamp(capsys, "plugins")
    assert code == 0
    rows = [line.split() for line in out.splitlines()]
    assert rows[0] == ["role", "name", "distribution", "version", "entry-point"]
    assert ["grounder", "aabb-mip", "tamp-grounder-opt", "0.1.0", "opt"] in rows
    assert ["feedback", "iis", "tamp-core", "0.1.0", "core"] in rows


def test_tamp_plugins_verbose_shows_roles_options_and_defaults(capsys):
    code, out, _ = _tamp(capsys, "plugins", "--verbose")
    assert code == 0
    block = out.split("grounder      sampling", 1)[1].split("\nmotion", 1)[0]
    assert "class tamp_grounder_sampling.sampler.SamplingGrounder; plugin API 1.2" in block
    assert "  mode: Literal['smp1', 'smp2'] = 'smp2'" in block
    assert "  buffer_samples: int = 50  (buffer poses drawn per placement" in block
    assert "options: none" in out.split("motion        planar", 1)[1]


def test_every_shipped_plugin_declares_the_plugin_api_it_uses(capsys):
    """As docs/plugins.md advises third-party authors: all of them declare the current
    version (they subclass the roles generic in their options, new in 1.1)."""
    from tamp_core import PLUGIN_API_VERSION
    from tamp_core.plugins import CORE, PROVIDERS

    code, out, _ = _tamp(capsys, "plugins", "--verbose")
    assert code == 0 and "plugin API undeclared" not in out
    declared = {p.distribution: p.api for p in load_registry().plugins}
    for distribution, _ in PROVIDERS.values():
        assert declared[distribution] == PLUGIN_API_VERSION, distribution
    assert declared[CORE] == PLUGIN_API_VERSION


def test_tamp_plugins_exits_non_zero_and_names_a_broken_plugin(tmp_path, monkeypatch, capsys):
    fake_distribution(
        tmp_path, "tamp-lattice", "lattice_broken", "import numpyy\n", entry_point="lattice"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    code, out, err = _tamp(capsys, "plugins")
    assert code == 1
    assert (
        "broken:\n  'lattice' (tamp-lattice): ModuleNotFoundError: No module named 'numpyy'" in out
    )
    assert "Traceback" not in out + err
    code, out, err = _tamp(capsys, "plugins", "--traceback")
    assert code == 1 and "Traceback (most recent call last)" in err and "numpyy" in err


def test_tamp_plugins_lists_clashes_and_what_the_allow_list_leaves_out(
    tmp_path, monkeypatch, capsys
):
    fake_distribution(tmp_path, "my-grounders", "mine_cli", _grounder_plugin("sampling"))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("TAMP_PLUGINS", "sampling,mine_cli,smt")
    code, out, _ = _tamp(capsys, "plugins")
    assert code == 0
    assert ["grounder", "my-grounders:sampling", "my-grounders", "0.1", "mine_cli"] in [
        line.split() for line in out.splitlines()
    ]
    assert "clashes:\n  grounder 'sampling' of my-grounders clashes with the shipped one" in out
    assert "not loaded (TAMP_PLUGINS=sampling,mine_cli,smt): " in out
    assert "planar (tamp-sim-planar)" in out


def test_a_pipeline_picks_a_clashing_component_by_its_distribution(tmp_path, monkeypatch):
    """With a third-party 'sampling' installed, smp2 still runs the shipped sampler (its
    options are the shipped one's), and 'my-grounders:sampling' runs the other."""
    from tamp_core.loop import solve
    from tamp_core.pipeline import PipelineSpec, load_pipeline
    from tests.conftest import op_problem

    source = """
from tamp_core.hookspecs import hookimpl
from tamp_grounder_sampling.sampler import SamplingGrounder

CALLS = []


class Mine(SamplingGrounder):
    name = "sampling"

    def ground(self, skeleton, check, deadline):
        CALLS.append(len(skeleton))
        return super().ground(skeleton, check, deadline)


@hookimpl
def tamp_components():
    return [Mine]
"""
    reg = _load_with(monkeypatch, tmp_path, ("my-grounders", "mine_pipe", source))
    problem = op_problem(3, 0)
    spec, label = load_pipeline("smp2")
    assert solve(problem, spec, reg, label, timeout_s=60).status == "solved"
    # a shipped name loads only its owner: the other distribution is not even imported
    assert "mine_pipe" not in sys.modules
    qualified = spec.model_dump()
    qualified["grounder"]["name"] = "my-grounders:sampling"
    plan = solve(problem, PipelineSpec.model_validate(qualified), reg, "mine", timeout_s=60)
    assert plan.status == "solved", plan.message
    assert sys.modules["mine_pipe"].CALLS


def test_a_lookup_does_not_change_what_the_registry_lists():
    """Entry points load lazily (a shipped name imports only its owner), but the lists read the
    same, in the fixed load order, whatever was asked for first."""
    asked = load_registry()
    assert asked.get("motion", "planar").name == "planar"
    fresh = load_registry()

    def listed(reg):
        return [(e.role, e.name, e.distribution, e.entry_point) for e in reg.components], [
            p.entry_point for p in reg.plugins
        ]

    assert listed(asked) == listed(fresh)


def test_a_registry_pickles_before_and_after_it_loads_plugins():
    import pickle

    reg = load_registry()
    assert pickle.loads(pickle.dumps(reg)).get("motion", "planar").name == "planar"
    reg.get("grounder", "sampling")
    copy = pickle.loads(pickle.dumps(reg))
    assert copy.get("grounder", "sampling") is reg.get("grounder", "sampling")
    assert [e.name for e in copy.components] == [e.name for e in reg.components]
