"""Every module of the package imports (catches a name removed from one module but used by another)."""

import importlib
import pkgutil

import pytest

import hexlib

MODULES = sorted(m.name for m in pkgutil.walk_packages(hexlib.__path__, "hexlib."))


@pytest.mark.parametrize("name", MODULES)
def test_module_imports(name):
    importlib.import_module(name)


def test_core_never_imports_the_notebook_layer():
    """The notebook layer (hexlib.book) may use the core; the core must not depend on it."""
    import ast
    from pathlib import Path

    root = Path(hexlib.__file__).parent
    for path in root.rglob("*.py"):
        if "book" in path.relative_to(root).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            mods = []
            if isinstance(node, ast.ImportFrom):
                mods = [("." * node.level) + (node.module or "")]
            elif isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            assert not any(m.startswith(("hexlib.book", ".book", "..book")) for m in mods), f"{path} imports the notebook layer"
