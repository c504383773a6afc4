"""Imports go one way (README "Layout"): in the package, kernels ← library; outside it, the book's studies
(``book/studies``) import the package and one another, and nothing in the package imports a study;
the book's build (``tools/``) imports nothing of the tests."""

import ast
import pathlib

import pytest

import tetherlib

PACKAGE = pathlib.Path(tetherlib.__file__).parent
ROOT = PACKAGE.parent
STUDIES = ROOT / "book" / "studies"
TOOLS = ROOT / "tools"
LOCAL = {"tetherlib", "studies", "build_book", "book_kernel", "conftest", "tests", "tools", "book", "benchmarks"}
"""Top-level names of this repository's own modules and folders (anything else is the standard library or a
third-party package)."""


def _floor(module):
    parts = module.split(".")
    if len(parts) > 1 and parts[1] == "core":
        return 0
    return 1


def _module_name(path, top):
    """``path``'s dotted module name, ``top`` being the folder that holds its top-level package."""
    parts = path.relative_to(top).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path, top):
    """(module name, absolute names of everything ``path`` imports, relative imports resolved), lazy imports too."""
    module = _module_name(path, top)
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                assert node.level <= len(parts), f"{module}: relative import above its top-level package"
                target = ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found += [f"{target}.{alias.name}" for alias in node.names] if node.module is None else [target]
        elif isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
    return module, found


def _top(name):
    return name.split(".")[0]


SOURCES = sorted(PACKAGE.rglob("*.py"))
STUDY_SOURCES = sorted(STUDIES.rglob("*.py"))


def test_the_studies_are_beside_the_chapters_not_in_the_package():
    assert (STUDIES / "__init__.py").is_file() and (STUDIES / "paper.py").is_file()
    assert not (PACKAGE / "studies").exists()
    assert (PACKAGE / "explorer.py").is_file() and (PACKAGE / "explorer.js").is_file()


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_package_imports_go_down_only_and_never_reach_the_book(path):
    module, imported = _imports(path, ROOT)
    for target in imported:
        assert _top(target) not in LOCAL - {"tetherlib"}, f"{module} imports {target}, which is not the package's"
        if _top(target) != "tetherlib" or module in ("tetherlib", "tetherlib.__main__"):
            continue  # the package top re-exports; __main__ is the CLI
        if target in ("tetherlib", "tetherlib.__version__"):
            continue  # the version string
        assert _floor(target) <= _floor(module), f"{module} (floor {_floor(module)}) imports {target}"
        if _floor(module) == 0:
            assert target.startswith("tetherlib.core"), f"kernel module {module} imports {target}"


@pytest.mark.parametrize("path", STUDY_SOURCES, ids=lambda p: str(p.relative_to(STUDIES)))
def test_studies_import_only_the_package_and_one_another(path):
    module, imported = _imports(path, STUDIES.parent)
    assert module.split(".")[0] == "studies"
    for target in imported:
        assert _top(target) not in LOCAL - {"tetherlib", "studies"}, f"{module} imports {target}"


@pytest.mark.parametrize("path", sorted(TOOLS.glob("*.py")), ids=lambda p: p.name)
def test_the_book_build_imports_nothing_of_the_tests(path):
    module, imported = _imports(path, TOOLS)
    text = path.read_text()
    for target in imported:
        assert not (_top(target) in ("conftest", "tests") or _top(target).startswith("test_")), \
            f"tools/{path.name} imports {target}"
    assert "ROOT / \"tests\"" not in text and "'tests'" not in text, f"tools/{path.name} reaches into tests/"


def test_no_module_is_over_800_lines():
    long = {str(p.relative_to(ROOT)): n for p in SOURCES + STUDY_SOURCES if (n := len(p.read_text().splitlines())) > 800}
    assert not long


def test_public_api_is_importable_from_the_top():
    for name in tetherlib.__all__:
        assert hasattr(tetherlib, name), name
