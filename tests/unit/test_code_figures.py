"""tools/code_figures.py on small synthetic package trees with exact answers."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import textwrap

import pytest

from tests.conftest import ROOT

TOOL = ROOT / "tools" / "code_figures.py"


@pytest.fixture(scope="module")
def cf():
    spec = importlib.util.spec_from_file_location("code_figures", TOOL)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["code_figures"] = mod
    spec.loader.exec_module(mod)
    return mod


def write_tree(root, files: dict[str, str]):
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text))
    return root


def row(fig: dict, name: str) -> str:
    return next(v for f, v, _ in fig["rows"] if f == name)


def test_in_function_imports_counted_top_level_not(cf, tmp_path):
    src = write_tree(tmp_path / "pkga", {
        "__init__.py": "",
        "b.py": "def g():\n    return 1\n",
        "a.py": """\
            import json
            from .b import g


            def f():
                from .b import g as g2
                import math  # deferred: only needed here
                import json
                return g, g2, math, json


            class C:
                def m(self):
                    import pkga.b

                    def inner():
                        from . import b
                        return b
                    return pkga, inner
            """,
    })
    pkg, modules, bad = cf.read_tree(src)
    assert pkg == "pkga" and not bad
    sites = cf.collect_imports(pkg, modules)
    own = [s for s in sites if s.in_function and s.own]
    other = [s for s in sites if s.in_function and not s.own]
    assert sorted(s.node.lineno for s in own) == [6, 14, 17]  # relative, absolute in a method, nested def
    assert sorted(s.node.lineno for s in other) == [7, 8]  # the stdlib imports inside f
    assert [cf.has_reason_comment(s) for s in other] == [True, False]
    assert not any(s.in_function for s in sites if s.node.lineno in (1, 2))  # top-level ones
    fig = cf.figures(src)
    assert row(fig, "in-function imports of the package's own modules") == "3 (a 3)"
    assert row(fig, "deferred imports of other libraries") == "2 (1 with a comment)"
    # every own import resolves to a module: `from . import b` -> pkga.b, `import pkga.b` -> pkga.b
    assert all(s.targets == ["pkga.b"] for s in sites if s.own)


def test_two_module_cycle_found(cf, tmp_path):
    src = write_tree(tmp_path / "pkgc", {
        "__init__.py": "",
        "a.py": "from . import b\n",
        "b.py": "def f():\n    from .a import x\n    return x\n",  # the back edge is an in-function import
        "c.py": "from .a import b\n",  # a name of a, not a submodule: c -> a
    })
    fig = cf.figures(src)
    assert row(fig, "import cycles between modules") == "1 (2 modules); 0 with the top-level imports alone"
    assert fig["lists"]["import cycles between modules"][0] == "2 modules: pkgc.a, pkgc.b"
    assert row(fig, "import cycles between top-level sub-packages").startswith("1 (2 nodes), 1 mutually importing")


def test_subpackage_cycle_through_its_init(cf, tmp_path):
    # c imports a name of sub's __init__; sub.m imports c: no module cycle, one between top-level nodes
    src = write_tree(tmp_path / "pkgs", {
        "__init__.py": "",
        "c.py": "from .sub import thing\nz = 1\n",
        "sub/__init__.py": "thing = 2\n",
        "sub/m.py": "from ..c import z\n",
    })
    pkg, modules, _ = cf.read_tree(src)
    edges, _ = cf.module_graph(cf.collect_imports(pkg, modules))
    assert edges == {"pkgs.c": {"pkgs.sub"}, "pkgs.sub.m": {"pkgs.c"}}
    fig = cf.figures(src)
    assert row(fig, "import cycles between modules").startswith("0;")
    assert row(fig, "import cycles between top-level sub-packages") == (
        "1 (2 nodes), 1 mutually importing pairs; 1 with the top-level imports alone")


def test_dag_has_no_cycles(cf, tmp_path):
    src = write_tree(tmp_path / "pkgd", {
        "__init__.py": "from . import a\n",
        "a.py": "from .b import y\nimport pkgd.c\n",
        "b.py": "from .c import z\ny = 1\n",
        "c.py": "import os\nz = 2\n",
    })
    fig = cf.figures(src)
    assert row(fig, "import cycles between modules") == "0; 0 with the top-level imports alone"
    assert row(fig, "import cycles between top-level sub-packages") == "0; 0 with the top-level imports alone"
    assert row(fig, "in-function imports of the package's own modules") == "0"
    assert cf.tarjan(["x", "y", "z"], {"x": {"y"}, "y": {"z"}}) == [["z"], ["y"], ["x"]]


def test_ninety_line_function_is_over_80(cf, tmp_path):
    body90 = "def long():\n" + "".join(f"    x{i} = {i}\n" for i in range(88)) + "    return 0\n"
    body80 = "def edge():\n" + "".join(f"    y{i} = {i}\n" for i in range(78)) + "    return 0\n"
    src = write_tree(tmp_path / "pkgf", {
        "__init__.py": "",
        "solver/__init__.py": "",
        "solver/k.py": "import math\n\n\n" + body90 + "\n\n" + body80,
    })
    pkg, modules, _ = cf.read_tree(src)
    lengths = {f.qualname: f.lines for f in cf.collect_functions(modules)}
    assert lengths == {"long": 90, "edge": 80}
    fig = cf.figures(src)
    assert row(fig, "functions over 80 lines") == "1"
    assert fig["lists"]["functions over 80 lines"] == ["  90  long  pkgf/solver/k.py:4"]
    assert row(fig, "longest function in solver/") == "90 lines: long (pkgf/solver/k.py:4)"
    assert row(fig, "longest function in geometry/") == "no functions"


def test_formulas_in_code_only(cf, tmp_path):
    src = write_tree(tmp_path / "pkgt", {
        "__init__.py": "",
        "law.py": '''\
            """p = f (sqrt(A / A0) - 1), Z0 = rho * c0 / A0"""
            import math


            def p(A, A0, f):
                return f * (math.sqrt(A / A0) - 1.0)
            ''',
        "doc.py": '''\
            # s = math.sqrt(A / A0)
            HELP = "p = f (sqrt(A / A0) - 1)"


            def z(rho, c0, A0, c2):
                """rho * c0 / A0"""
                return rho * c2 / A0
            ''',
    })
    fig = cf.figures(src)
    assert row(fig, "modules that compute the tube law") == "1 (law)"
    assert row(fig, "formula 'characteristic impedance' written in") == "0 modules"
    assert row(cf.figures(src, keep_strings=True), "modules that compute the tube law") == "2 (doc, law)"


def test_command_line(tmp_path):
    src = write_tree(tmp_path / "pkgm", {"__init__.py": "", "a.py": "def f():\n    from . import b\n",
                                         "b.py": "from . import a\n"})
    out = subprocess.run([sys.executable, str(TOOL), "--src", str(src), "--markdown", "--list"],
                         capture_output=True, text=True, check=True).stdout
    assert "| figure | value | how counted |" in out
    assert "| in-function imports of the package's own modules | 1 (a 1) |" in out
    assert "- `pkgm/a.py:2  from . import b`" in out
