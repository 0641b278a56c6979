"""The folder -> import-root mapping (docs/architecture.md, "Layers") stays complete and honest."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
MAPPED = {"usan_gym": "usan_gym", "envs": "usan_gym.envs", "agents": "usan_gym.agents", "configs": "usan_gym.configs"}


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _package_folders() -> set[str]:
    """Every folder under the mapped top-level folders that holds Python or YAML files, as an import name."""
    names = set()
    for folder, root_name in MAPPED.items():
        for path in (ROOT / folder).rglob("*"):
            if path.suffix in (".py", ".yaml") and "__pycache__" not in path.parts:
                rel = path.parent.relative_to(ROOT / folder)
                names.add(".".join([root_name, *rel.parts]) if rel.parts else root_name)
    return names


def test_package_dir_maps_the_design_folders() -> None:
    package_dir = _pyproject()["tool"]["setuptools"]["package-dir"]
    assert package_dir == {v: k for k, v in MAPPED.items()}


def test_every_package_folder_is_listed() -> None:
    listed = set(_pyproject()["tool"]["setuptools"]["packages"])
    missing = _package_folders() - listed
    assert not missing, f"folders not listed in pyproject [tool.setuptools] packages: {sorted(missing)}"
    stale = listed - _package_folders()
    assert not stale, f"listed packages without a folder: {sorted(stale)}"


def _folder_of(package: str) -> Path:
    """The source folder of an import name, through the longest mapped prefix."""
    parts = package.split(".")
    for n in range(len(parts), 0, -1):
        prefix = ".".join(parts[:n])
        if prefix in MAPPED.values():
            folder = next(k for k, v in MAPPED.items() if v == prefix)
            return ROOT / folder / Path(*parts[n:])
    raise AssertionError(f"{package} is under no mapped folder")


def test_every_python_package_has_an_init() -> None:
    for name in _pyproject()["tool"]["setuptools"]["packages"]:
        assert (_folder_of(name) / "__init__.py").is_file(), f"{name} has no __init__.py"


def test_no_top_level_imports_of_mapped_folders() -> None:
    offenders = []
    for folder in MAPPED:
        for path in list((ROOT / folder).rglob("*.py")) + list((ROOT / "tests").rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                mods = []
                if isinstance(node, ast.Import):
                    mods = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    mods = [node.module]
                offenders += [f"{path.relative_to(ROOT)}: {m}" for m in mods
                              if m.split(".")[0] in ("envs", "agents", "configs")]
    assert not offenders, f"import through usan_gym.<name>, not the folder name: {offenders}"


def test_no_tests_init() -> None:
    assert not list((ROOT / "tests").rglob("__init__.py"))


def test_installed_package_resolves_mapped_folders() -> None:
    code = ("import usan_gym.envs, usan_gym.agents, usan_gym.configs, importlib.resources as r;"
            "print(usan_gym.envs.__file__); print(sorted(p.name for p in r.files('usan_gym.configs.scenarios')"
            ".iterdir() if p.name.endswith('.yaml')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd="/")
    lines = out.stdout.strip().splitlines()
    assert Path(lines[0]).parent.name == "envs"
    assert "hallway.yaml" in lines[1] and "multi_context.yaml" in lines[1]


def test_importing_the_package_does_not_import_torch_or_pybullet() -> None:
    code = "import sys, usan_gym; print('torch' in sys.modules, 'pybullet' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd="/")
    assert out.stdout.split() == ["False", "False"]
