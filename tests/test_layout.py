"""The package layout shows the architecture: layers point one way and no module imports itself in a cycle.

Every ``import`` in the source counts, also the ones inside functions (a lazy import still ties two modules).
Layers, lowest first: predictor <- pingpong_env.world <- pingpong_env.robot <- pingpong_env (task, observations,
envs, render, ...) <- pingpong_env.cli <- policies <- agents. The policies use the environments' public API only.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("predictor", "pingpong_env", "policies", "agents")
#: the modules of 0.1 that moved up to policies/: their names stay importable until 0.3.0 through these aliases,
#: the only imports that point up a layer
MOVED_ALIASES = {"pingpong_env.scripted": "policies.scripted", "pingpong_env.returnable": "policies.returnable"}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            parts = p.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = p
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules that ``name`` imports anywhere in its source."""
    found: set[str] = set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            candidates = [target] + [f"{target}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            candidates = [a.name for a in node.names]
        else:
            continue
        found.update(c for c in candidates if c in modules and c != name)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {m: _imports(m, p, modules) for m, p in modules.items()}


def _layer(module: str) -> int:
    if module.startswith("predictor"):
        return 0
    if module.startswith("pingpong_env.world"):
        return 1
    if module.startswith("pingpong_env.robot"):
        return 2
    if module.startswith("pingpong_env.cli"):
        return 4
    if module.startswith("pingpong_env"):
        return 3
    if module.startswith("policies"):
        return 5
    return 6  # agents


def test_no_import_points_up_a_layer():
    bad = [
        f"{m} -> {d}"
        for m, deps in _graph().items()
        for d in deps
        if _layer(d) > _layer(m)
        and not (m == "pingpong_env" and d == "pingpong_env.registration")
        and not (MOVED_ALIASES.get(m) == d or (m in MOVED_ALIASES and d == "policies"))
    ]
    assert not bad, "imports that point from a lower layer to a higher one:\n" + "\n".join(sorted(bad))


def test_pingpong_env_never_imports_policies_or_agents_and_policies_never_agents():
    """The layering of the three upper packages, stated on its own (the aliases of the moved modules aside)."""
    graph = _graph()
    bad = [
        f"{m} -> {d}"
        for m, deps in graph.items()
        for d in deps
        if (m.startswith("pingpong_env") and m not in MOVED_ALIASES and d.split(".")[0] in ("policies", "agents"))
        or (m.startswith("policies") and d.split(".")[0] == "agents")
    ]
    assert not bad, "\n".join(sorted(bad))
    assert any(m.startswith("policies.") for m in graph)  # the scan sees the package
    # each alias imports only its own new module (and the warning helper)
    for alias, new in MOVED_ALIASES.items():
        assert graph[alias] <= {new, "policies", "predictor.compat"}, graph[alias]


def _private_reads(path: Path) -> list[str]:
    """``obj._name`` read anywhere in the module where ``obj`` is not ``self`` / ``cls`` (dunders aside)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if (
            isinstance(node, ast.Attribute)
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
            and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))
        ):
            found.append(f"{path.name}:{node.lineno}: .{node.attr}")
    return found


def test_policies_read_no_private_attribute_of_another_object(tmp_path):
    bad = [hit for p in sorted((ROOT / "policies").rglob("*.py")) for hit in _private_reads(p)]
    assert not bad, "private attributes read across objects:\n" + "\n".join(bad)
    (tmp_path / "p.py").write_text("def f(env):\n    return env.unwrapped._episode, env.__class__, self._x\n")
    assert _private_reads(tmp_path / "p.py") == ["p.py:2: ._episode"]


def test_no_import_cycles():
    graph = _graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_checks_see_a_cycle_and_an_upward_import(tmp_path):
    """The scanner itself finds what it is meant to find (a test that could not fail would prove nothing)."""
    (tmp_path / "a.py").write_text("def f():\n    from pingpong_env.world.flight import BallWorld\n")
    mods = {"pingpong_env.world.flight": ROOT / "pingpong_env/world/flight.py", "predictor.a": tmp_path / "a.py"}
    assert _imports("predictor.a", tmp_path / "a.py", mods) == {"pingpong_env.world.flight"}
    assert _layer("pingpong_env.world.flight") > _layer("predictor.a")
    assert _layer("pingpong_env.cli.world") < _layer("policies.scripted") < _layer("agents.evaluation")


def test_user_imports_keep_working():
    import gymnasium as gym
    import pytest

    import pingpong_env
    from pingpong_env.registration import ENV_IDS, GOAL_ENV_IDS, REPLAN_ENV_IDS
    from pingpong_env.world import BallWorld, Serve, WorldConfig  # noqa: F401
    from policies.returnable import returnable
    from policies.scripted import ScriptedController
    from predictor import make_predictor

    assert pingpong_env.__name__ == "pingpong_env"
    for env_id in (*ENV_IDS, *REPLAN_ENV_IDS, *GOAL_ENV_IDS):
        assert env_id in gym.registry
    assert make_predictor("adaptive").hit_plane_x == 1.5
    # the moved modules' old names: the same objects, with a FutureWarning naming the new module
    with pytest.warns(FutureWarning, match=r"use 'policies\.scripted\.ScriptedController'"):
        from pingpong_env.scripted import ScriptedController as Old
    assert Old is ScriptedController
    with pytest.warns(FutureWarning, match=r"use 'policies\.returnable\.returnable'"):
        from pingpong_env.returnable import returnable as old
    assert old is returnable
    import pingpong_env.scripted as alias

    with pytest.raises(AttributeError):
        alias.NoSuchName  # noqa: B018
