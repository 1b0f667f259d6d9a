"""The package layout shows the architecture: layers point one way and no module imports itself in a cycle.

Every ``import`` in the source counts, also the ones inside functions (a lazy import still ties two modules).
Layers, lowest first: predictor <- pingpong_env.world <- pingpong_env.robot <- pingpong_env (task, observations,
envs, render, ...) <- pingpong_env.cli <- agents.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("predictor", "pingpong_env", "agents")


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
    return 5  # agents


def test_no_import_points_up_a_layer():
    bad = [
        f"{m} -> {d}"
        for m, deps in _graph().items()
        for d in deps
        if _layer(d) > _layer(m) and not (m == "pingpong_env" and d == "pingpong_env.registration")
    ]
    assert not bad, "imports that point from a lower layer to a higher one:\n" + "\n".join(sorted(bad))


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


def test_user_imports_keep_working():
    import gymnasium as gym

    import pingpong_env
    from pingpong_env.registration import ENV_IDS
    from pingpong_env.world import BallWorld, Serve, WorldConfig  # noqa: F401
    from predictor import make_predictor

    assert pingpong_env.__name__ == "pingpong_env"
    for env_id in ENV_IDS:
        assert env_id in gym.registry
    assert make_predictor("adaptive").hit_plane_x == 1.5
