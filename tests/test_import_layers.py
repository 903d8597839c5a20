"""The library's layers point one way: the LeafSystems import nothing that composes them, entry points share helpers
through paloco_drake.cli, never by importing one another.

Read from the source with ast (every import, at module level or inside a function), so the check needs no
import of pydrake or torch and sees imports that only run on some paths.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[1] / "paloco_drake"

FOUNDATION_MODULES = frozenset(
    {
        "paloco_drake.action",
        "paloco_drake.arrays",
        "paloco_drake.force_window",
        "paloco_drake.go1_state",
        "paloco_drake.heading",
        "paloco_drake.models.go1",
        "paloco_drake.models.go1.constants",
        "paloco_drake.observation",
        "paloco_drake.privileged",
        "paloco_drake.rotations",
        "paloco_drake.terrain",
    }
)
"""What a LeafSystem may build on (besides other systems): layouts, conventions and plain data, none of which
composes systems into a Diagram."""

ENTRY_POINT_MODULES = ("paloco_drake.simulate", "paloco_drake.evaluate", "paloco_drake.bench")


def module_path(module: str) -> Path | None:
    """The source file of a paloco_drake module (None for a name that is not one, e.g. a class)."""
    relative = Path(*module.split(".")[1:])
    for candidate in (PACKAGE_ROOT / relative.with_suffix(".py"), PACKAGE_ROOT / relative / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def imported_project_modules(source: str, importer: str) -> set[str]:
    """The paloco_drake modules a module's source imports (``from paloco_drake import privileged`` names
    paloco_drake.privileged; ``from paloco_drake.scene import add_go1`` names paloco_drake.scene)."""
    package = importer.rsplit(".", 1)[0]
    modules: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            modules.update(alias.name for alias in node.names if alias.name.startswith("paloco_drake"))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the importer's package, one level up per extra dot
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            if not base.startswith("paloco_drake"):
                continue
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                modules.add(submodule if module_path(submodule) is not None else base)
    return modules


def module_imports(module: str) -> set[str]:
    return imported_project_modules(module_path(module).read_text(), module)


def system_modules() -> list[str]:
    return sorted(f"paloco_drake.systems.{path.stem}" for path in (PACKAGE_ROOT / "systems").glob("*.py"))


def layering_violations(system_sources: dict[str, str]) -> list[str]:
    """'importer -> imported' for each import of a system module outside the systems and the foundation."""
    violations = []
    for importer, source in sorted(system_sources.items()):
        for imported in sorted(imported_project_modules(source, importer)):
            if imported == "paloco_drake.systems" or imported.startswith("paloco_drake.systems."):
                continue
            if imported not in FOUNDATION_MODULES:
                violations.append(f"{importer} -> {imported}")
    return violations


def test_systems_import_only_the_foundation_and_each_other():
    sources = {module: module_path(module).read_text() for module in system_modules()}
    assert len(sources) >= 10
    assert layering_violations(sources) == []


@pytest.mark.parametrize(
    "broken_source",
    [
        "from paloco_drake.scenarios import ForceWindow\n",
        "def build():\n    from paloco_drake.scene import SceneTerrain\n",
        "from paloco_drake import evaluation\n",
        "import paloco_drake.controller\n",
    ],
)
def test_the_check_sees_a_system_that_imports_what_composes_it(broken_source):
    violations = layering_violations({"paloco_drake.systems.broken": broken_source})
    assert len(violations) == 1 and violations[0].startswith("paloco_drake.systems.broken -> ")


def test_the_foundation_builds_on_itself_alone():
    for module in sorted(FOUNDATION_MODULES):
        assert module_path(module) is not None, module
        outside = module_imports(module) - FOUNDATION_MODULES
        assert outside == set(), f"{module} imports {sorted(outside)}"


def test_entry_points_do_not_import_one_another():
    for module in ENTRY_POINT_MODULES:
        others = module_imports(module) & (set(ENTRY_POINT_MODULES) - {module})
        assert others == set(), f"{module} imports {sorted(others)} (share helpers through paloco_drake.cli)"
