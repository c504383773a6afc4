"""The three floors import only downwards: kernels ← library ← studies (README "Layout")."""

import ast
import pathlib

import pytest

import tetherlib

PACKAGE = pathlib.Path(tetherlib.__file__).parent


def _floor(module):
    parts = module.split(".")
    if len(parts) > 1 and parts[1] == "core":
        return 0
    if len(parts) > 1 and parts[1] == "studies":
        return 2
    return 1


def _imports(path):
    """Absolute names of the tetherlib modules that ``path`` imports (relative imports resolved)."""
    module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    if path.name == "__init__.py":
        module = module[: -len(".__init__")]
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("tetherlib"):
                if node.module is None:
                    found += [f"{target}.{alias.name}" for alias in node.names]
                else:
                    found.append(target)
        elif isinstance(node, ast.Import):
            found += [alias.name for alias in node.names if alias.name.startswith("tetherlib")]
    return module, found


SOURCES = sorted(PACKAGE.rglob("*.py"))


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_go_down_only(path):
    module, imported = _imports(path)
    if module in ("tetherlib", "tetherlib.__main__"):
        return  # the package top re-exports; __main__ is the CLI
    for target in imported:
        if target in ("tetherlib", "tetherlib.__version__"):
            continue  # the version string
        assert _floor(target) <= _floor(module), f"{module} (floor {_floor(module)}) imports {target}"
        if _floor(module) == 0:
            assert target.startswith("tetherlib.core"), f"kernel module {module} imports {target}"


def test_no_module_is_over_800_lines():
    long = {str(p.relative_to(PACKAGE)): n for p in SOURCES if (n := len(p.read_text().splitlines())) > 800}
    assert not long


def test_public_api_is_importable_from_the_top():
    for name in tetherlib.__all__:
        assert hasattr(tetherlib, name), name
