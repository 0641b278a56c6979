"""The layering of docs/architecture.md, enforced on the source.

Layers, lowest first: the core (``usan_gym`` top-level modules) <- ``usan_gym.envs`` and
``usan_gym.agents`` (neither imports the other) <- the applications ``usan_gym.experiments`` (the
episode runner, evaluation, benchmarks) <- ``usan_gym.datasets`` <- ``usan_gym.training`` <-
``usan_gym.cli``. A module may import its own
layer and the ones below. The tests also reject import cycles, private names imported across packages
and project imports inside functions (only heavy optional libraries may be imported there, each with
a comment saying why).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"usan_gym": ROOT / "usan_gym", "usan_gym.envs": ROOT / "envs", "usan_gym.agents": ROOT / "agents"}

#: Layer rank of each package; an import must not go to a higher rank. envs and agents share rank 1
#: but may not import each other (checked separately).
RANKS = {"core": 0, "usan_gym.envs": 1, "usan_gym.agents": 1, "usan_gym.experiments": 2, "usan_gym.datasets": 3,
         "usan_gym.training": 4, "usan_gym.cli": 5}
APPLICATIONS = ("usan_gym.cli", "usan_gym.experiments", "usan_gym.datasets", "usan_gym.training")

#: Libraries that may be imported inside a function (slow to import, optional for env users).
LAZY_OK = ("torch", "stable_baselines3", "ray", "matplotlib", "sklearn", "scipy", "tensorboard", "imageio_ffmpeg")


@dataclass(frozen=True)
class ImportSite:
    """One import statement of one project module."""

    module: str
    target: str
    names: tuple[str, ...]
    line: int
    in_function: bool


def _module_files() -> dict[str, Path]:
    """Import name -> source file of every project module."""
    files: dict[str, Path] = {}
    for root_name, folder in FOLDERS.items():
        for path in folder.rglob("*.py"):
            if "__pycache__" in path.parts:
                continue
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            name = ".".join([root_name, *parts])
            if root_name == "usan_gym" and parts and parts[0] in ("envs", "agents"):
                continue
            files[name] = path
    return files


MODULES = _module_files()


def _package_of(module: str, files: dict[str, Path]) -> str:
    """The package a module belongs to (itself for a package's ``__init__``)."""
    return module if files[module].name == "__init__.py" else module.rpartition(".")[0]


def _imports(module: str, path: Path) -> list[ImportSite]:
    """Every import statement of ``module``, absolute names, with whether it sits in a function."""
    tree = ast.parse(path.read_text(), filename=str(path))
    sites: list[ImportSite] = []
    package = _package_of(module, MODULES)

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            if isinstance(child, ast.Import):
                sites.extend(ImportSite(module, a.name, (), child.lineno, in_function) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    anchor = package.split(".")[: len(package.split(".")) - child.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                sites.append(ImportSite(module, base, tuple(a.name for a in child.names), child.lineno, in_function))
            visit(child, inner)

    visit(tree, False)
    return sites


SITES = [site for name, path in MODULES.items() for site in _imports(name, path)]


def _layer(module: str) -> str:
    for app in (*APPLICATIONS, "usan_gym.envs", "usan_gym.agents"):
        if module == app or module.startswith(app + "."):
            return app
    return "core"


def _targets(site: ImportSite) -> list[str]:
    """Project modules an import reaches: ``from pkg import mod`` reaches the submodule, else the package."""
    if not site.target.startswith("usan_gym"):
        return []
    if not site.names:
        return [site.target]
    subs = [f"{site.target}.{n}" for n in site.names if f"{site.target}.{n}" in MODULES]
    rest = [n for n in site.names if f"{site.target}.{n}" not in MODULES]
    return subs + ([site.target] if rest else [])


def test_the_module_scan_sees_every_layer() -> None:
    layers = {_layer(m) for m in MODULES}
    assert layers == set(RANKS), f"layers found: {sorted(layers)}"
    assert len(SITES) > 100


def test_no_import_goes_up_a_layer() -> None:
    offenders = []
    for site in SITES:
        for target in _targets(site):
            source_layer, target_layer = _layer(site.module), _layer(target)
            sideways = {source_layer, target_layer} == {"usan_gym.envs", "usan_gym.agents"}
            if RANKS[target_layer] > RANKS[source_layer] or sideways:
                offenders.append(f"{site.module}:{site.line} ({source_layer}) imports {target} ({target_layer})")
    assert not offenders, "\n".join(offenders)


def test_no_import_cycles() -> None:
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for site in SITES:
        graph[site.module].update(t for t in _targets(site) if t in MODULES and t != site.module)
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def dfs(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                dfs(nxt, stack)
        stack.pop()
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            dfs(module, [])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_private_name_crosses_a_package() -> None:
    offenders = []
    for site in SITES:
        if not site.target.startswith("usan_gym"):
            continue
        source_package = _package_of(site.module, MODULES)
        target_package = _package_of(site.target, MODULES) if site.target in MODULES else site.target
        for name in site.names:
            private = name.startswith("_") and not name.startswith("__")
            if private and target_package != source_package:
                offenders.append(f"{site.module}:{site.line} imports {site.target}.{name}")
        if any(part.startswith("_") and not part.startswith("__") for part in site.target.split(".")):
            offenders.append(f"{site.module}:{site.line} imports private module {site.target}")
    assert not offenders, "\n".join(offenders)


def _has_reason(path: Path, line: int) -> bool:
    """A comment on the import's line or above its block of consecutive import lines."""
    lines = path.read_text().splitlines()
    if "#" in lines[line - 1]:
        return True
    k = line - 2
    while k >= 0 and lines[k].strip().startswith(("import ", "from ")):
        k -= 1
    return k >= 0 and lines[k].strip().startswith("#")


def test_imports_inside_functions_are_only_heavy_optional_libraries_with_a_reason() -> None:
    offenders = []
    for site in SITES:
        if not site.in_function or site.target == "__future__":
            continue
        top = site.target.split(".")[0]
        where = f"{site.module}:{site.line} imports {site.target} inside a function"
        if top not in LAZY_OK:
            offenders.append(where)
        elif not _has_reason(MODULES[site.module], site.line):
            offenders.append(where + " without a comment saying why")
    assert not offenders, "\n".join(offenders)
