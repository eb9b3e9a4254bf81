"""Print the code-structure figures a maintainer tracks, for any source tree of a package.

    .venv/bin/python tools/code_figures.py [--src PATH] [--markdown] [--list] [--keep-strings]

PATH is the package directory (the one holding its ``__init__.py``); by default the ``src/cow_pipeline``
of the checkout this script lives in. The package's name is PATH's last component. Figures:

1. in-function imports of the package's own modules: ``import``/``from ... import`` statements anywhere
   inside a ``def`` body (at any depth: methods, nested functions, classes inside functions) whose module
   is the package's own (a relative import, or an absolute ``<pkg>``/``<pkg>.x``);
2. deferred imports of other libraries: the other in-function import statements (stdlib and third
   party); they are allowed with a reason, so how many have a comment on their line (or a comment
   line right above) is printed beside the count;
3. import cycles: the module graph has an edge for every import of a package module anywhere in a file
   (top level and in functions). Relative imports are resolved to dotted names; ``from X import n``
   imports the submodule ``X.n`` when that is a module of the tree, else the module ``X`` (for a
   package, its ``__init__``); ``import X.Y`` imports ``X.Y``. Parent packages that Python also runs
   are not added. The count is the number of strongly connected components (Tarjan) of more than one
   module. The same is counted on the graph of top-level nodes: every sub-package
   (``<pkg>.io``, ``<pkg>.geometry``, ...) is one node, every top-level module file (``<pkg>.cli``, the
   package's ``__init__`` as ``<pkg>``) is its own node; the mutually importing pairs are counted too;
4. the longest function in ``solver/`` and in ``geometry/`` (``end_lineno - lineno + 1`` from the
   ``def`` line, decorators not included; a nested function counts inside its parent and also on its
   own) and the number of functions over 80 lines in the whole package;
5. modules that compute the tube law p(A), its inverse or the wave speed: a HEURISTIC, a module counts
   when its code matches one of TUBE_LAW_PATTERNS (a square root of A / A0 written out). A module that
   only calls another module's tube-law function, or writes the law with other variable names, is
   not found;
6. formulas written in more than one module: for each of FORMULAS, the modules whose code matches.

"Code" in 5 and 6 is the source text with the comments (tokenize), the docstrings (ast) and, unless
--keep-strings is given, every other string literal blanked out: a formula quoted in a ``doc=`` text
or an error message is prose, not a computation. Blanking keeps line numbers, so --list can say
file:line. The regexes are deliberately simple; every match is listed with --list so that a false
positive can be seen.

Only the standard library is used, so that the script runs on any checkout, old or new, without the
package being importable.
"""

from __future__ import annotations

import argparse
import ast
import io
import re
import sys
import tokenize
from collections import defaultdict
from pathlib import Path

LONG_FUNCTION_LINES = 80  # "over 80 lines": end_lineno - lineno + 1 > 80
LONGEST_IN = ("solver", "geometry")  # sub-packages whose longest function is reported

# Figure 5. A square root of A / A0 (the stretch s = sqrt(A / A0) that every form of the tube law, its
# inverse and the wave speed c(A) is written with) or a power of A / A0:
TUBE_LAW_PATTERNS = (
    r"sqrt\(\s*A\w*\s*\*\s*invA0",  # math.sqrt(A * invA0), sqrt(Ak * invA0): the solver kernels keep 1 / A0
    r"sqrt\(\s*A\s*/\s*A0",  # sqrt(A / A0)
    r"math\.sqrt\(A\s*/",  # math.sqrt(A / <reference area of another name>)
    r"np\.sqrt\(A\s*/",  # np.sqrt(A / ...)
    r"A\s*/\s*A0\)\s*\*\*\s*0\.5",  # (A / A0) ** 0.5
    r"\(A\s*/\s*A0\)\s*\*\*",  # (A / A0) ** L / 2 or any other power
)

# Figure 6: name -> ((regex, what it finds), ...); a module counts when any of them matches its code.
FORMULAS = {
    "compliance": (
        # C' = dA/dp = A / (rho c^2), from the wave speed (solver/start.py and solver/slow_modes.py:
        # `A / (grid.rho * c**2)`)
        (r"\bA\w*\s*/\s*\(\s*(?:\w+\.)*rho\w*\s*\*\s*c\w*\s*\*\*\s*2", "A / (rho c**2)"),
        # the same with c^2 kept as one name: A / (rho * c2)
        (r"\bA\w*\s*/\s*\(\s*(?:\w+\.)*rho\w*\s*\*\s*c2\b", "A / (rho c2)"),
        # C = 3 A r / (2 E h) of a thin elastic wall (physics/structured_tree.py:
        # `3.0 * A * r_cm / (2.0 * eh_over_r * r_cm)`)
        (r"\b3(?:\.0*)?\s*\*\s*A\w*\s*(?:\*\s*r\w*\s*)?/\s*\(\s*2(?:\.0*)?\s*\*", "3 A [r] / (2 ...)"),
        # dA/dp of the laws p = p0 + L f (s^L - 1) written out: 2 A^1.5 / (f sqrt(A0)) (olufsen),
        # 2 A0 / f at A = A0 (both laws), 1.5 A / (E h / r) (the thin wall above); none is in the tree
        # today, they are kept to catch a copy written that way
        (r"\b2(?:\.0*)?\s*\*\s*A\w*\s*\*\*\s*1\.5", "2 A**1.5"),
        (r"\b2(?:\.0*)?\s*\*\s*A0\w*\s*/\s*\(?\s*(?:\w+\.)*f\b", "2 A0 / f"),
        (r"\b1\.5\s*\*\s*A0?\w*\s*/", "1.5 A / ..."),
        # a difference quotient dA / dp. (The brief's `C = .*A0.*/.*f` is left out: it takes any line
        # assigning C that mentions A0, a slash and an f.)
        (r"\bdA\w*\s*/\s*dp\b", "dA / dp"),
    ),
    "stiffness fit": (
        # Olufsen's E h / r0 = k1 exp(k2 r0) + k3 (physics/wall.py `wall.k1_dyn_cm2 * np.exp(wall.k2_per_cm
        # * r0)`, its derivative `k1 * k2 * np.exp(k2 * r0)`, physics/structured_tree.py `self.k1_dyn_cm2 *
        # math.exp(self.k2_per_cm * r_cm)`)
        (r"exp\(\s*(?:\w+\.)*k2\w*\s*\*", "exp(k2 * r)"),
        (r"\bk1\w*\s*\*\s*(?:np\.|math\.)?exp\(", "k1 * exp(...)"),
    ),
    "characteristic impedance": (
        # Z0 = rho c0 / A0 (io/openbf.py `rho * c0 / a0`); not `rho * c2 / A` (dp/dA in solver/kernels.py:
        # c2 is c^2) and not `rho * c` alone (an impedance per velocity, analysis/wave_intensity.py)
        (r"\brho\w*\s*\*\s*c0?\s*/\s*\(?\s*[aA]0?\b", "rho * c[0] / A[0]"),
        # the same with the wave speed as a call: cases.py `blood.density_g_cm3 * float(wave_speed0(...)) / A0`
        (r"(?:\brho|density)\w*\s*\*\s*(?:float\(\s*)?(?:\w+\.)*wave_speed0?\(.*?\)\)?\s*/\s*\(?\s*[aA]0?\b",
         "rho * wave_speed(...) / A"),
        # rho c / A with the density as the divisor's partner: c * rho / A
        (r"\bc0?\s*\*\s*(?:\w+\.)*rho\w*\s*/\s*\(?\s*[aA]0?\b", "c * rho / A"),
    ),
}


# ---- reading the tree ----------------------------------------------------------------------------

class Module:
    """One source file of the package: dotted name, path, source, ast."""

    def __init__(self, name: str, path: Path, rel: str, is_pkg: bool, source: str, tree: ast.Module):
        self.name, self.path, self.rel, self.is_pkg, self.source, self.tree = name, path, rel, is_pkg, source, tree
        self._code, self._comments = {}, None

    def comments(self) -> dict[int, bool]:
        """{line: is the comment the whole line} of every comment."""
        if self._comments is None:
            self._comments = {}
            try:
                for tok in tokenize.generate_tokens(io.StringIO(self.source).readline):
                    if tok.type == tokenize.COMMENT:
                        self._comments[tok.start[0]] = not tok.line[:tok.start[1]].strip()
            except (tokenize.TokenError, IndentationError, SyntaxError):
                pass
        return self._comments

    def code(self, keep_strings: bool = False) -> str:
        if keep_strings not in self._code:
            self._code[keep_strings] = strip_source(self.source, self.tree, keep_strings)
        return self._code[keep_strings]


def read_tree(src: Path) -> tuple[str, dict[str, Module], list[str]]:
    """(package name, {dotted name: Module}, files that could not be parsed)."""
    src = src.resolve()
    pkg = src.name
    modules, bad = {}, []
    for path in sorted(src.rglob("*.py")):
        rel_parts = path.relative_to(src).parts
        if any(not p.isidentifier() for p in rel_parts[:-1]) or "__pycache__" in rel_parts:
            continue
        stem = path.stem
        is_pkg = stem == "__init__"
        parts = [pkg, *rel_parts[:-1]] + ([] if is_pkg else [stem])
        rel = "/".join((pkg, *rel_parts))
        try:
            source = path.read_text(encoding="utf-8")
            tree = ast.parse(source, filename=str(path))
        except (SyntaxError, UnicodeDecodeError, ValueError):
            bad.append(rel)
            continue
        name = ".".join(parts)
        modules[name] = Module(name, path, rel, is_pkg, source, tree)
    return pkg, modules, bad


# ---- comments, docstrings and strings out --------------------------------------------------------

def _docstring_nodes(tree: ast.Module):
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                    and isinstance(first.value.value, str)):
                yield first.value


def strip_source(source: str, tree: ast.Module, keep_strings: bool = False) -> str:
    """`source` with comments, docstrings and (unless keep_strings) all string literals replaced by
    spaces; lines and columns stay where they were."""
    lines = source.splitlines(keepends=True)
    chars = [list(line) for line in lines]

    def char_col(row: int, byte_col: int) -> int:  # ast columns are UTF-8 byte offsets
        return len(lines[row - 1].encode("utf-8")[:byte_col].decode("utf-8", errors="ignore"))

    def blank(start, end):
        (r0, c0), (r1, c1) = start, end
        for r in range(r0, r1 + 1):
            if r - 1 >= len(chars):
                break
            row = chars[r - 1]
            a = c0 if r == r0 else 0
            b = c1 if r == r1 else len(row)
            for i in range(a, min(b, len(row))):
                if row[i] not in "\r\n":
                    row[i] = " "

    docs = [((d.lineno, char_col(d.lineno, d.col_offset)), (d.end_lineno, char_col(d.end_lineno, d.end_col_offset)))
            for d in _docstring_nodes(tree)]
    string_types = {tokenize.STRING}
    if not keep_strings and hasattr(tokenize, "FSTRING_MIDDLE"):
        string_types.add(tokenize.FSTRING_MIDDLE)
    try:
        for tok in tokenize.generate_tokens(io.StringIO(source).readline):
            if tok.type == tokenize.COMMENT:
                blank(tok.start, tok.end)
            elif tok.type in string_types:
                if not keep_strings or any(s <= tok.start and tok.end <= e for s, e in docs):
                    blank(tok.start, tok.end)
    except (tokenize.TokenError, IndentationError, SyntaxError):
        pass
    return "".join("".join(row) for row in chars)


# ---- imports -------------------------------------------------------------------------------------

class ImportSite:
    """One import statement: where, whether inside a function, and the package modules it imports."""

    def __init__(self, module: Module, node, in_function: bool, own: bool, targets: list[str]):
        self.module, self.node, self.in_function, self.own, self.targets = module, node, in_function, own, targets

    @property
    def where(self) -> str:
        return f"{self.module.rel}:{self.node.lineno}"

    def text(self) -> str:
        return ast.unparse(self.node) if hasattr(ast, "unparse") else type(self.node).__name__


def _walk_imports(tree: ast.AST):
    """(import node, inside a def?) for every import statement."""
    stack = [(tree, False)]
    while stack:
        node, in_def = stack.pop()
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child, in_def
            stack.append((child, in_def or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                                ast.Lambda))))


def _is_own(name: str, pkg: str) -> bool:
    return name == pkg or name.startswith(pkg + ".")


def _existing_prefix(name: str, modules) -> str | None:
    parts = name.split(".")
    while parts:
        cand = ".".join(parts)
        if cand in modules:
            return cand
        parts.pop()
    return None


def resolve_import(module: Module, node, pkg: str, modules) -> tuple[bool, list[str]]:
    """(is it an import of the package's own modules, the package modules it imports)."""
    if isinstance(node, ast.Import):
        own_names = [a.name for a in node.names if _is_own(a.name, pkg)]
        targets = [t for t in (_existing_prefix(n, modules) for n in own_names) if t]
        return bool(own_names), targets
    if node.level == 0:
        if not node.module or not _is_own(node.module, pkg):
            return False, []
        base = node.module
    else:
        here = module.name.split(".") if module.is_pkg else module.name.split(".")[:-1]
        if node.level - 1 > len(here) - 1:
            return True, []  # beyond the package's top: unresolvable, still the package's own
        here = here[:len(here) - (node.level - 1)]
        base = ".".join(here + ([node.module] if node.module else []))
    targets = []
    for alias in node.names:
        sub = f"{base}.{alias.name}"
        if alias.name != "*" and sub in modules:
            targets.append(sub)
        else:
            t = _existing_prefix(base, modules)
            if t:
                targets.append(t)
    return True, list(dict.fromkeys(targets))


def collect_imports(pkg: str, modules) -> list[ImportSite]:
    sites = []
    for mod in modules.values():
        for node, in_def in _walk_imports(mod.tree):
            own, targets = resolve_import(mod, node, pkg, modules)
            sites.append(ImportSite(mod, node, in_def, own, targets))
    sites.sort(key=lambda s: (s.module.rel, s.node.lineno))
    return sites


def has_reason_comment(site: ImportSite) -> bool:
    """A comment on the import's line(s), or a comment line right above it."""
    comments = site.module.comments()
    return (comments.get(site.node.lineno - 1, False)
            or any(r in comments for r in range(site.node.lineno, site.node.end_lineno + 1)))


# ---- cycles ----------------------------------------------------------------------------------------

def tarjan(nodes, edges) -> list[list[str]]:
    """Strongly connected components of the graph (iterative Tarjan); edges: {node: set(nodes)}."""
    index, low, on_stack, stack, comps = {}, {}, set(), [], []
    counter = 0
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(sorted(edges.get(root, ()))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            advanced = False
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                    advanced = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                comps.append(sorted(comp))
    return comps


def module_graph(sites: list[ImportSite]):
    """({importer: {imported}}, {(importer, imported): [sites]}) over the package's modules."""
    edges, where = defaultdict(set), defaultdict(list)
    for s in sites:
        for t in s.targets:
            if t != s.module.name:
                edges[s.module.name].add(t)
                where[(s.module.name, t)].append(s)
    return edges, where


def top_node(name: str, pkg: str) -> str:
    """The top-level node of a module: its sub-package, or itself for a top-level module file."""
    parts = name.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else pkg


def collapse(edges, where, pkg: str):
    top_edges, top_where = defaultdict(set), defaultdict(list)
    for (a, b), ss in where.items():
        ta, tb = top_node(a, pkg), top_node(b, pkg)
        if ta != tb:
            top_edges[ta].add(tb)
            top_where[(ta, tb)].extend(ss)
    return top_edges, top_where


def cycles(nodes, edges) -> list[list[str]]:
    return sorted((c for c in tarjan(sorted(nodes), edges) if len(c) > 1), key=lambda c: (-len(c), c))


# ---- functions -----------------------------------------------------------------------------------

class Function:
    def __init__(self, module: Module, node, qualname: str):
        self.module, self.node, self.qualname = module, node, qualname
        self.lines = node.end_lineno - node.lineno + 1

    @property
    def where(self) -> str:
        return f"{self.module.rel}:{self.node.lineno}"


def collect_functions(modules) -> list[Function]:
    out = []
    for mod in modules.values():
        stack = [(mod.tree, "")]
        while stack:
            node, prefix = stack.pop()
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    q = prefix + child.name
                    out.append(Function(mod, child, q))
                    stack.append((child, q + "."))
                elif isinstance(child, ast.ClassDef):
                    stack.append((child, prefix + child.name + "."))
                else:
                    stack.append((child, prefix))
    out.sort(key=lambda f: (f.module.rel, f.node.lineno))
    return out


# ---- formulas ------------------------------------------------------------------------------------

def matches(modules, patterns, keep_strings=False) -> dict[str, list[tuple[int, str]]]:
    """{module: [(line, matched text)]} of the modules whose code matches any of `patterns`."""
    rx = re.compile("|".join(f"(?:{p})" for p in patterns))
    out = {}
    for name, mod in modules.items():
        code = mod.code(keep_strings)
        hits = [(code.count("\n", 0, m.start()) + 1, m.group(0)) for m in rx.finditer(code)]
        if hits:
            out[name] = hits
    return out


# ---- the figures ---------------------------------------------------------------------------------

def figures(src: Path, keep_strings: bool = False) -> dict:
    """Every figure as data: {"rows": [(figure, value, how counted)], "lists": {figure: [lines]}}."""
    pkg, modules, bad = read_tree(src)
    if not modules:
        raise SystemExit(f"no Python modules under {src}")
    sites = collect_imports(pkg, modules)
    rows, lists = [], {}

    def add(figure, value, how, listing=None):
        rows.append((figure, value, how))
        if listing is not None:
            lists[figure] = listing

    fn_sites = [s for s in sites if s.in_function]
    own_fn = [s for s in fn_sites if s.own]
    other_fn = [s for s in fn_sites if not s.own]
    by_top = defaultdict(int)
    for s in own_fn:
        node = top_node(s.module.name, pkg)
        by_top["__init__" if node == pkg else node.split(".")[-1]] += 1
    split = ", ".join(f"{k} {v}" for k, v in sorted(by_top.items(), key=lambda kv: (-kv[1], kv[0])))
    add("in-function imports of the package's own modules", f"{len(own_fn)}" + (f" ({split})" if split else ""),
        "import statements inside a def body (any depth) of a relative or absolute own module",
        [f"{s.where}  {s.text()}" for s in own_fn])
    with_reason = sum(has_reason_comment(s) for s in other_fn)
    add("deferred imports of other libraries", f"{len(other_fn)} ({with_reason} with a comment)",
        "the other import statements inside a def body; 'with a comment': on its line or a comment line right above",
        [f"{s.where}  {s.text()}" + ("" if has_reason_comment(s) else "   [no comment]") for s in other_fn])

    edges, where = module_graph(sites)
    mod_cycles = cycles(modules, edges)
    edges_top_level, where_top_level = module_graph([s for s in sites if not s.in_function])
    at_import = cycles(modules, edges_top_level)
    add("import cycles between modules", f"{len(mod_cycles)}"
        + (f" ({sum(map(len, mod_cycles))} modules)" if mod_cycles else "")
        + f"; {len(at_import)} with the top-level imports alone",
        "strongly connected components (Tarjan) of >1 module; edges: every own import, top level and in "
        "functions; `from X import n` -> X.n if a module, else X",
        [f"{len(c)} modules: " + ", ".join(c) for c in mod_cycles]
        + [f"with the top-level imports alone, {len(c)} modules: " + ", ".join(c) for c in at_import])
    top_edges, top_where = collapse(edges, where, pkg)
    tops = {top_node(n, pkg) for n in modules}
    top_cycles = cycles(tops, top_edges)
    top_at_import = cycles(tops, collapse(edges_top_level, where_top_level, pkg)[0])
    pairs = sorted((a, b) for a in top_edges for b in top_edges[a] if a < b and a in top_edges.get(b, ()))
    short = lambda n: n[len(pkg) + 1:] if n.startswith(pkg + ".") else n  # noqa: E731

    def sites_of(a, b):
        ss = top_where[(a, b)]
        return f"{short(a)}->{short(b)}: {len(ss)} import(s), e.g. " + ", ".join(s.where for s in ss[:3])

    pair_lines = [f"{short(a)} <-> {short(b)}   [{sites_of(a, b)}; {sites_of(b, a)}]" for a, b in pairs]
    add("import cycles between top-level sub-packages", f"{len(top_cycles)}"
        + (f" ({', '.join(str(len(c)) for c in top_cycles)} nodes), {len(pairs)} mutually importing pairs"
           if top_cycles else "") + f"; {len(top_at_import)} with the top-level imports alone",
        "the module graph with each sub-package one node and each top-level module file its own node; "
        "mutually importing: A imports B and B imports A",
        [f"{len(c)} nodes: " + ", ".join(short(n) for n in c) for c in top_cycles] + pair_lines
        + [f"with the top-level imports alone, {len(c)} nodes: " + ", ".join(short(n) for n in c)
           for c in top_at_import])

    funcs = collect_functions(modules)
    for sub in LONGEST_IN:
        inside = [f for f in funcs if f.module.rel.startswith(f"{pkg}/{sub}/")]
        if inside:
            f = max(inside, key=lambda f: (f.lines, -f.node.lineno))
            value = f"{f.lines} lines: {f.qualname} ({f.where})"
        else:
            value = "no functions"
        add(f"longest function in {sub}/", value, "end_lineno - lineno + 1 from the def line; nested functions "
            "within their parent and on their own")
    long = sorted((f for f in funcs if f.lines > LONG_FUNCTION_LINES), key=lambda f: (-f.lines, f.where))
    add(f"functions over {LONG_FUNCTION_LINES} lines", f"{len(long)}",
        f"whole package, end_lineno - lineno + 1 > {LONG_FUNCTION_LINES}",
        [f"{f.lines:4d}  {f.qualname}  {f.where}" for f in long])

    what = "code without comments and docstrings" + ("" if keep_strings else " or other strings")
    tube = matches(modules, TUBE_LAW_PATTERNS, keep_strings)
    add("modules that compute the tube law", f"{len(tube)}" + (f" ({', '.join(short(m) for m in tube)})"
                                                               if tube else ""),
        f"heuristic: TUBE_LAW_PATTERNS (sqrt of A / A0) over the {what}",
        [f"{modules[m].rel}:{ln}  {txt}" for m, hits in tube.items() for ln, txt in hits])
    for name, pats in FORMULAS.items():
        found = matches(modules, [p for p, _ in pats], keep_strings)
        add(f"formula '{name}' written in", f"{len(found)} modules"
            + (f" ({', '.join(short(m) for m in found)})" if found else ""),
            f"FORMULAS['{name}'] ({'; '.join(d for _, d in pats)}) over the {what}",
            [f"{modules[m].rel}:{ln}  {txt}" for m, hits in found.items() for ln, txt in hits])
    if bad:
        add("files not parsed", f"{len(bad)}", "syntax or encoding errors; left out of every figure", bad)
    return {"package": pkg, "src": str(src), "modules": len(modules), "rows": rows, "lists": lists}


def render(fig: dict, markdown: bool, show_lists: bool) -> str:
    out = []
    head = f"{fig['package']} at {fig['src']}: {fig['modules']} modules"
    if markdown:
        out += [f"**{head}**", "", "| figure | value | how counted |", "|---|---|---|"]
        esc = lambda s: str(s).replace("|", "\\|")  # noqa: E731
        out += [f"| {esc(f)} | {esc(v)} | {esc(h)} |" for f, v, h in fig["rows"]]
    else:
        out.append(head)
        out += [f"{f}: {v}" for f, v, _ in fig["rows"]]
    if show_lists:
        for f, lines in fig["lists"].items():
            if lines:
                out += ["", f"## {f}" if markdown else f"--- {f}:"]
                out += [f"- `{ln}`" if markdown else f"  {ln}" for ln in lines]
    return "\n".join(out)


def main(argv=None) -> int:
    default = Path(__file__).resolve().parents[1] / "src" / "cow_pipeline"
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--src", type=Path, default=default, help=f"the package directory (default {default})")
    ap.add_argument("--markdown", action="store_true", help='a markdown table: "figure", "value", "how counted"')
    ap.add_argument("--list", action="store_true", help="also list the imports, cycles, long functions and "
                                                        "formula matches with file:line")
    ap.add_argument("--keep-strings", action="store_true", help="search formulas in string literals too "
                                                                "(only comments and docstrings blanked)")
    args = ap.parse_args(argv)
    if not args.src.is_dir():
        ap.error(f"not a directory: {args.src}")
    print(render(figures(args.src, args.keep_strings), args.markdown, args.list))
    return 0


if __name__ == "__main__":
    sys.exit(main())
