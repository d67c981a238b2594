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


def _imports(tree):
    import ast

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            yield node.module or "", [a.name for a in node.names], node.level


def test_no_module_imports_another_modules_private_names():
    """Private helpers (``_name``) stay in their module: what another module needs is public."""
    import ast
    from pathlib import Path

    root = Path(hexlib.__file__).parent
    for path in list(root.rglob("*.py")) + list(root.parent.joinpath("tools").glob("*.py")) \
            + list(root.parent.joinpath("benchmarks").glob("*.py")):
        for module, names, level in _imports(ast.parse(path.read_text())):
            if module == "__future__":
                continue
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            assert not private, f"{path} imports private names {private} from {'.' * level}{module}"


def test_notebooks_use_only_public_names():
    import json
    import re
    from pathlib import Path

    for nb in sorted(Path(hexlib.__file__).parents[1].glob("notebooks/[0-9][0-9]_*.ipynb")):
        code = "\n".join("".join(c["source"]) for c in json.loads(nb.read_text())["cells"] if c["cell_type"] == "code")
        assert not re.search(r"from hexlib[\w.]* import[^\n]*\b_[a-z]", code), f"{nb.name} imports a private name"
        assert not re.search(r"hexlib(\.\w+)*\._[a-z]", code), f"{nb.name} reaches into a private module or name"
        assert "hexlib.model.assemble" not in code and "hexlib.model.sim" not in code, \
            f"{nb.name} reaches into the model's internals (use hexlib / hexlib.model)"
