"""Translate the numba kernel of ``formation_lib`` to JavaScript (ES modules).

The in-browser engine (``book/_static/live/engine/``) must integrate exactly
what the Python package integrates. Rather than keeping two copies of the laws
and of the closed loop, this script translates the numba-style Python of
``formation_lib/_laws.py``, ``formation_lib/_kernel.py`` and
``formation_lib/_metric_core.py`` with :mod:`ast` into JavaScript, and writes the
scenario rules (``formation_lib._rules`` with the dataclasses' defaults,
``formation_lib.scenario.engine_schema``) as data to ``scenario.gen.mjs``; the scenario
rules that are plain-Python code (``formation_lib/_checks.py``, parts of ``_rules.py``) go
through ``tools/pyjs.py`` to ``checks.gen.mjs`` and ``rules.gen.mjs``. It
accepts only the small subset those files use (scalar float arithmetic, ``numpy``
ufuncs on scalars, indexing of 1-D to 3-D arrays, ``for ... in range``, ``while``,
``if``, tuple returns and unpacking, module constants) and stops with
``file:line: message`` on anything else, so a change to the kernel that the
translation cannot follow is noticed at once.

Semantics kept from Python (numba):

* ``a % b`` is the floored modulo of Python (``$np.mod``), ``a // b`` the
  floored division, ``int(x)`` truncates, builtin ``min``/``max`` keep
  Python's order of comparison (so NaN propagates as in Python);
* ``x ** n`` with an integer literal ``n`` multiplies as numba does
  (``$np.ipow``); other powers are ``Math.pow``;
* ``np.sign``, ``np.sinc``, ``np.minimum``/``np.maximum`` as numba implements
  them for scalars;
* a function returning a tuple writes it into the shared scratch array
  ``$R`` and the caller unpacks it right after the call (no allocation in the
  hot loop);
* a loop variable keeps its last value after the loop, as in Python.

Arrays: 1-D arrays are ``Float64Array``; 2-D arrays are JavaScript arrays of
``Float64Array`` rows (``A[i, j]`` is ``A[i][j]``, ``A[i]`` is a row); arrays
of 3 or more dimensions are flat ``Float64Array`` with a ``shape`` property,
indexed in C order. The dimension of every array is inferred from its use
across the translated functions.

The outermost loops of ``_run_one`` call ``$np.tick()``, which throws once a
wall-clock budget is spent, so a browser tab cannot hang on a long run.

Usage::

    python tools/jsgen.py           # regenerate the generated modules
    python tools/jsgen.py --check   # exit 1 if a generated module is stale
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pyjs  # noqa: E402  (the translator of plain Python, beside this file)

ROOT = Path(__file__).resolve().parent.parent
OUT_DIR = ROOT / "book" / "_static" / "live" / "engine"


@dataclass
class Module:
    """One Python source translated to one JavaScript module."""

    source: str            # path relative to ROOT
    target: str            # file name in OUT_DIR
    roots: tuple | None    # functions to translate (with what they call); None = every njit one
    budget_in: tuple = ()  # functions whose outermost loops tick the wall-clock budget
    inline: bool = False   # inline this module's functions into their callers
    inline_functions: tuple = ()  # or only these (pure) functions
    # module constants the engine may change per run: read from `export const SWITCHES`
    # (an object) instead of written in as their values; Python's stay constants to numba
    switches: tuple = ()


MODULES = (
    Module("formation_lib/_laws.py", "laws.gen.mjs", None, inline=True),
    Module("formation_lib/_kernel.py", "kernel.gen.mjs",
           ("_motion_input", "_init_controller", "_safety_filter", "_rhs", "_check", "_run_one"),
           budget_in=("_run_one",),
           # inlined: V8 does not inline functions this large into _rhs, and a call boxes
           # each double argument (a heap number per argument per call)
           inline_functions=("_motion_input", "_measure_cs", "_ism_step", "_disturbed",
                             "_disturbance"),
           switches=("WITH_MIN_DISTANCE",)),
    Module("formation_lib/_metric_core.py", "metrics.gen.mjs", None),
)

JS_RESERVED = {
    "arguments", "await", "break", "case", "catch", "class", "const", "continue", "debugger",
    "default", "delete", "do", "else", "enum", "eval", "export", "extends", "false", "finally",
    "for", "function", "if", "implements", "import", "in", "instanceof", "interface", "let",
    "new", "null", "package", "private", "protected", "public", "return", "static", "super",
    "switch", "this", "throw", "true", "try", "typeof", "var", "void", "while", "with", "yield",
    "Math", "Infinity", "NaN", "undefined", "Number", "Array", "Float64Array", "Object",
}

# numpy scalar functions -> JavaScript (name, arity)
NP_FUNCS = {
    "cos": "Math.cos", "sin": "Math.sin", "tan": "Math.tan", "arctan2": "Math.atan2",
    "arctan": "Math.atan", "arcsin": "Math.asin", "arccos": "Math.acos", "tanh": "Math.tanh",
    "sinh": "Math.sinh", "cosh": "Math.cosh", "hypot": "$np.hypot", "sqrt": "Math.sqrt",
    "exp": "Math.exp", "log": "Math.log", "log1p": "Math.log1p", "expm1": "Math.expm1",
    "abs": "Math.abs", "absolute": "Math.abs", "fabs": "Math.abs", "floor": "Math.floor",
    "ceil": "Math.ceil", "sign": "Math.sign", "isfinite": "Number.isFinite",
    "isnan": "Number.isNaN", "minimum": "$np.minimum", "maximum": "$np.maximum",
    "sinc": "$np.sinc", "copysign": "$np.copysign", "square": "$np.square",
    "fmod": "$np.fmod",
    # an integer counter typed int64 from its first value (numba compiles a callee once
    # per argument type, a literal 0 included)
    "int64": "Math.trunc",
}
NP_CONSTS = {"pi": "Math.PI", "inf": "Infinity", "e": "Math.E", "nan": "NaN"}
MATH_FUNCS = {"cos": "Math.cos", "sin": "Math.sin", "sqrt": "Math.sqrt", "exp": "Math.exp",
              "atan2": "Math.atan2", "hypot": "$np.hypot", "fabs": "Math.abs",
              "isfinite": "Number.isFinite", "floor": "Math.floor", "log": "Math.log"}
ALLOC_FUNCS = {"zeros", "empty", "ones", "zeros_like", "empty_like", "ones_like"}
NUMPY_ALIASES = {"np", "numpy"}
IGNORED_KWARGS = {"dtype"}


# one error for both translators: a construct outside the translatable subset
Unsupported = pyjs.Unsupported
fail = pyjs.fail


# ---------------------------------------------------------------- module analysis

@dataclass
class FuncInfo:
    name: str
    node: ast.FunctionDef
    module: ModuleInfo
    params: list[str]
    defaults: list[ast.expr]
    njit: bool
    ret_arity: int = 0          # 0: scalar or nothing, n >= 2: returns an n-tuple
    dims: dict = field(default_factory=dict)   # name -> number of dimensions (arrays only)
    locals_: list[str] = field(default_factory=list)


@dataclass
class ModuleInfo:
    spec: Module
    path: Path
    tree: ast.Module
    text: str
    funcs: dict
    consts: dict                # name -> ast.expr (numeric module constants)
    imports: dict               # alias -> ModuleInfo (translated sibling modules)
    values: dict = field(default_factory=dict)  # name -> float or int (evaluated constants)
    selected: list = field(default_factory=list)


def _is_njit(node: ast.FunctionDef) -> bool:
    for dec in node.decorator_list:
        target = dec.func if isinstance(dec, ast.Call) else dec
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name == "njit" or name == "jit":
            return True
    return False


def _numeric_const(expr: ast.expr, consts: dict) -> bool:
    """Whether ``expr`` is built from numbers, np.pi/np.inf and earlier constants."""
    for node in ast.walk(expr):
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                return False
        elif isinstance(node, ast.Name):
            if node.id not in consts and node.id not in NUMPY_ALIASES:
                return False
        elif isinstance(node, ast.Attribute):
            if not (isinstance(node.value, ast.Name) and node.value.id in NUMPY_ALIASES
                    and node.attr in NP_CONSTS):
                return False
        elif not isinstance(node, (ast.BinOp, ast.UnaryOp, ast.operator, ast.unaryop,
                                   ast.Load)):
            return False
    return True


def _evaluate(expr: ast.expr, values: dict):
    """Value of a numeric constant expression, computed in Python (IEEE doubles, as numba)."""
    import math

    env = {"np": None, "numpy": None, **values}
    code = ast.unparse(expr)
    names = {"pi": repr(math.pi), "inf": "float('inf')", "e": repr(math.e),
             "nan": "float('nan')"}
    for alias in NUMPY_ALIASES:
        code = re.sub(rf"\b{alias}\.(pi|inf|e|nan)\b", lambda m: names[m.group(1)], code)
    return eval(code, {"__builtins__": {"float": float}}, env)  # noqa: S307 (numbers only)


def _literal(value) -> str:
    """JavaScript literal of a constant's value (parenthesised when negative)."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value) if value >= 0 else f"({value})"
    if value != value:
        return "NaN"
    if value in (float("inf"), float("-inf")):
        return "Infinity" if value > 0 else "(-Infinity)"
    return repr(value) if value >= 0 else f"({value!r})"


def load_module(spec: Module, known: dict, root: Path = ROOT) -> ModuleInfo:
    path = root / spec.source
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text, filename=spec.source)
    info = ModuleInfo(spec, path, tree, text, {}, {}, {})
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            args = node.args
            if args.vararg or args.kwarg or args.kwonlyargs or args.posonlyargs:
                info.funcs[node.name] = None  # untranslatable signature; fails if selected
                continue
            info.funcs[node.name] = FuncInfo(node.name, node, info, [a.arg for a in args.args],
                                             list(args.defaults), _is_njit(node))
        elif isinstance(node, ast.Assign) and len(node.targets) == 1 \
                and isinstance(node.targets[0], ast.Name):
            if _numeric_const(node.value, info.consts):
                name = node.targets[0].id
                info.consts[name] = node.value
                info.values[name] = _evaluate(node.value, info.values)
        elif isinstance(node, ast.ImportFrom) and node.level == 1:
            for alias in node.names:
                mod = known.get(alias.name)
                if mod is not None:
                    info.imports[alias.asname or alias.name] = mod
    return info


def _called_functions(info: ModuleInfo, fn: FuncInfo):
    """(module, name) of every translated function ``fn`` calls."""
    for node in ast.walk(fn.node):
        if isinstance(node, ast.Call):
            f = node.func
            if isinstance(f, ast.Name) and f.id in info.funcs:
                yield info, f.id
            elif isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) \
                    and f.value.id in info.imports:
                yield info.imports[f.value.id], f.attr


def select_functions(modules: list[ModuleInfo]) -> None:
    """Pick the functions to translate: the roots and everything they call."""
    todo = []
    for m in modules:
        if m.spec.roots is None:
            todo += [(m, n) for n, f in m.funcs.items() if f is not None and f.njit]
        else:
            for n in m.spec.roots:
                if n not in m.funcs:
                    raise Unsupported(None, f"{m.spec.source}: function {n!r} not found "
                                            f"(update MODULES in tools/jsgen.py)")
                todo.append((m, n))
    seen = set()
    while todo:
        m, n = todo.pop()
        if (m.spec.source, n) in seen:
            continue
        fn = m.funcs.get(n)
        if fn is None:
            raise Unsupported(None, f"{m.spec.source}: {n!r} is called by translated code but "
                                    f"is not a plain function of the module")
        if not fn.njit:
            raise Unsupported(fn.node, f"{n}: called by translated code but not @njit")
        seen.add((m.spec.source, n))
        m.selected.append(n)
        todo += list(_called_functions(m, fn))
    for m in modules:  # keep source order
        order = list(m.funcs)
        m.selected.sort(key=order.index)


def _resolve(info: ModuleInfo, func: ast.expr) -> FuncInfo | None:
    if isinstance(func, ast.Name) and func.id in info.funcs:
        return info.funcs[func.id]
    if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name) \
            and func.value.id in info.imports:
        return info.imports[func.value.id].funcs.get(func.attr)
    return None


def _body_nodes(fn: FuncInfo):
    """Nodes of the function body (without nested function definitions)."""
    for stmt in fn.node.body:
        yield from ast.walk(stmt)


def infer_returns(modules: list[ModuleInfo]) -> None:
    """Tuple arity of each translated function's return value (fixpoint over calls)."""
    fns = [m.funcs[n] for m in modules for n in m.selected]
    changed = True
    while changed:
        changed = False
        for fn in fns:
            arities = set()
            for node in _body_nodes(fn):
                if isinstance(node, ast.Return) and node.value is not None:
                    v = node.value
                    if isinstance(v, ast.Tuple):
                        arities.add(len(v.elts))
                    elif isinstance(v, ast.Call) and (g := _resolve(fn.module, v.func)) \
                            and g.ret_arity:
                        arities.add(g.ret_arity)
                    else:
                        arities.add(0)
            if len(arities) > 1 and any(arities):
                fail(fn.node, f"{fn.name}: returns tuples of different sizes or a tuple and a "
                              f"scalar ({sorted(arities)})")
            arity = max(arities) if arities else 0
            if arity != fn.ret_arity:
                fn.ret_arity = arity
                changed = True


def _subscript_parts(node: ast.Subscript):
    idx = node.slice
    parts = list(idx.elts) if isinstance(idx, ast.Tuple) else [idx]
    for p in parts:
        if isinstance(p, ast.Slice):
            fail(node, "slices are not supported: write the copy as a loop")
    return parts


def infer_dims(modules: list[ModuleInfo]) -> None:
    """Number of dimensions of every array variable (fixpoint over assignments and calls)."""
    fns = [m.funcs[n] for m in modules for n in m.selected]

    def bump(fn, name, d):
        if d > fn.dims.get(name, 0):
            fn.dims[name] = d
            return True
        return False

    def expr_dims(fn, e) -> int:
        if isinstance(e, ast.Name):
            return fn.dims.get(e.id, 0)
        if isinstance(e, ast.Subscript) and isinstance(e.value, ast.Name):
            base = fn.dims.get(e.value.id, 0)
            return max(0, base - len(_subscript_parts(e)))
        if isinstance(e, ast.Call) and isinstance(e.func, ast.Attribute) \
                and isinstance(e.func.value, ast.Name) and e.func.value.id in NUMPY_ALIASES \
                and e.func.attr in ALLOC_FUNCS:
            if not e.args:
                fail(e, f"np.{e.func.attr} needs a shape")
            a = e.args[0]
            if e.func.attr.endswith("_like"):
                return max(1, expr_dims(fn, a))
            return len(a.elts) if isinstance(a, ast.Tuple) else 1
        if isinstance(e, ast.Call) and isinstance(e.func, ast.Attribute) \
                and e.func.attr == "copy" and isinstance(e.func.value, ast.Name):
            return fn.dims.get(e.func.value.id, 0)
        return 0

    changed = True
    while changed:
        changed = False
        for fn in fns:
            for node in _body_nodes(fn):
                if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name):
                    changed |= bump(fn, node.value.id, len(_subscript_parts(node)))
                elif isinstance(node, ast.Subscript) and isinstance(node.value, ast.Attribute) \
                        and node.value.attr == "shape" and isinstance(node.value.value, ast.Name):
                    k = node.slice
                    if not (isinstance(k, ast.Constant) and isinstance(k.value, int)):
                        fail(node, "shape must be indexed by an integer literal")
                    changed |= bump(fn, node.value.value.id, k.value + 1)
                elif isinstance(node, ast.Assign):
                    d = expr_dims(fn, node.value)
                    for t in node.targets:
                        if isinstance(t, ast.Name) and d:
                            changed |= bump(fn, t.id, d)
                        elif isinstance(t, ast.Name) and fn.dims.get(t.id, 0):
                            changed |= bump(fn, t.id, 0)
                elif isinstance(node, ast.Call):
                    g = _resolve(fn.module, node.func)
                    if g is None:
                        continue
                    for k, a in enumerate(node.args):
                        if k >= len(g.params):
                            fail(node, f"too many arguments to {g.name}")
                        p = g.params[k]
                        d = expr_dims(fn, a)
                        if d:
                            changed |= bump(g, p, d)
                        dg = g.dims.get(p, 0)
                        if dg and isinstance(a, ast.Name):
                            changed |= bump(fn, a.id, dg)
                        elif dg and isinstance(a, ast.Subscript) and isinstance(a.value, ast.Name):
                            changed |= bump(fn, a.value.id, dg + len(_subscript_parts(a)))
            for node in _body_nodes(fn):  # partial indexing of flat arrays is not supported
                if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name):
                    d = fn.dims.get(node.value.id, 0)
                    k = len(_subscript_parts(node))
                    if d >= 3 and k != d:
                        fail(node, f"{node.value.id} has {d} dimensions: index all of them "
                                   f"(got {k}); sub-arrays of 3-D arrays are not supported")


# ---------------------------------------------------------------- code generation

PREC = {"||": 1, "&&": 2, "cmp": 4, "+": 5, "-": 5, "*": 6, "/": 6, "unary": 7, "atom": 9}


class Shared:
    """State shared by a function's writer and the writers of the calls it inlines."""

    def __init__(self, out: ModuleInfo):
        self.out = out              # the module being written
        self.lines: list[str] = []
        self.counter = 0
        self.const_refs: dict[str, str] = {}   # local copy name -> "alias.NAME"

    def next(self) -> int:
        self.counter += 1
        return self.counter


def _assigned_names(fn: FuncInfo) -> list[str]:
    out: list[str] = []
    for sub in _body_nodes(fn):
        if isinstance(sub, ast.Name) and isinstance(sub.ctx, ast.Store) and sub.id != "_" \
                and sub.id not in out:
            out.append(sub.id)
    return out


def _inlined(g: FuncInfo) -> bool:
    return g.module.spec.inline or g.name in g.module.spec.inline_functions


def _writes_arrays(fn: FuncInfo) -> bool:
    for sub in _body_nodes(fn):
        targets = sub.targets if isinstance(sub, ast.Assign) else \
            [sub.target] if isinstance(sub, ast.AugAssign) else []
        for t in targets:
            for n in ast.walk(t):
                if isinstance(n, ast.Subscript):
                    return True
    return False


class FunctionWriter:
    def __init__(self, fn: FuncInfo, budget: bool, shared: Shared | None = None,
                 rename: dict | None = None, indent: int = 1, results: list | None = None,
                 label: str | None = None):
        self.fn = fn
        self.info = fn.module
        self.shared = shared or Shared(fn.module)
        self.indent = indent
        self.budget = budget
        self.depth = 0  # loop nesting
        self.rename = rename          # inlined function: Python name -> JavaScript name
        self.results = results        # inlined function: names receiving the return value
        self.label = label            # inlined function: label of its block (None: no break)
        self.views: dict = {}         # inlined 1-D parameter bound to a row: name -> (base, offset)

    @property
    def lines(self) -> list[str]:
        return self.shared.lines

    # -- helpers
    def emit(self, text: str):
        self.shared.lines.append("  " * self.indent + text)

    def new_tmp(self, stem: str = "t") -> str:
        return f"${stem}{self.shared.next()}"

    def js_name(self, name: str) -> str:
        if self.rename is not None and name in self.rename:
            return self.rename[name]
        return name + "$" if name in JS_RESERVED else name

    def dims(self, name: str) -> int:
        return self.fn.dims.get(name, 0)

    @staticmethod
    def stride_names(js: str, d: int) -> list[str]:
        return [f"{js}$s{k}" for k in range(1, d)]

    @staticmethod
    def stride_values(js: str, d: int) -> list[str]:
        out = []
        for k in range(1, d):
            out.append(" * ".join(f"{js}.shape[{m}]" for m in range(k, d)))
        return out

    def set_strides(self, js: str, d: int, keyword: str = ""):
        """Emit the strides of the flat C-order array ``js`` (after it is bound)."""
        for name, value in zip(self.stride_names(js, d), self.stride_values(js, d)):
            self.emit(f"{keyword}{name} = {value};")

    def const_ref(self, module: ModuleInfo, name: str) -> str:
        """A module constant, as its value: V8 loads module bindings at every use. A switch
        (Module.switches) of the module being written is read from its SWITCHES object."""
        if name in module.spec.switches:
            if module is not self.shared.out:
                fail(None, f"switch {name} of {module.spec.source} read from another module")
            return f"SWITCHES.{name}"
        return _literal(module.values[name])

    def const_binding(self, module: ModuleInfo, name: str) -> str:
        """A module constant by name, as the written module sees it."""
        out = self.shared.out
        if module is out:
            return name
        for alias, other in out.imports.items():
            if other is module:
                local = f"{alias}${name}"
                self.shared.const_refs[local] = f"{alias}.{name}"
                return local
        fail(None, f"{out.spec.source} does not import {module.spec.source} (constant {name})")

    def func_ref(self, g: FuncInfo) -> str:
        out = self.shared.out
        if g.module is out:
            return g.name
        for alias, other in out.imports.items():
            if other is g.module:
                return f"{alias}.{g.name}"
        fail(None, f"{out.spec.source} does not import {g.module.spec.source} ({g.name})")

    def capture(self, produce):
        """Run ``produce`` with emitted lines diverted; return (lines, its result)."""
        saved = self.shared.lines
        self.shared.lines = []
        try:
            value = produce()
            return self.shared.lines, value
        finally:
            self.shared.lines = saved

    def inline_call(self, e: ast.Call, g: FuncInfo) -> list[str]:
        """Emit the body of ``g`` in place; return the names holding its return value(s)."""
        if _writes_arrays(g):
            fail(e, f"{g.name} writes into an array and cannot be inlined")
        nodes = self.call_arg_nodes(e, g)
        views = {}
        args = []
        for p, a in zip(g.params, nodes):
            if isinstance(a, ast.Subscript) and isinstance(a.value, ast.Name) \
                    and a.value.id not in self.views and self.dims(a.value.id) >= 2 \
                    and len(_subscript_parts(a)) < self.dims(a.value.id):
                d = self.dims(a.value.id)
                parts = _subscript_parts(a)
                if len(parts) != d - 1:
                    fail(a, "only rows (all indices but the last) can be passed to a function")
                base = self.name_load(a.value)
                strides = self.stride_names(base, d)
                offset = " + ".join(f"{self.factor(q)} * {st}" for q, st in zip(parts, strides))
                views[p] = (base, offset, strides[-1])
                args.append(None)
            else:
                args.append(self.expr(a)[0])
        k = self.shared.next()
        results = [f"$r{k}"] if not g.ret_arity else [f"$r{k}_{j}" for j in range(g.ret_arity)]
        returns = [n for n in _body_nodes(g) if isinstance(n, ast.Return)]
        body = [st for st in g.node.body
                if not (isinstance(st, ast.Expr) and isinstance(st.value, ast.Constant))]
        straight = len(returns) == 1 and body and body[-1] is returns[0]
        label = None if straight else f"$inl{k}"
        self.emit(f"let {', '.join(r + ' = 0' for r in results)};")
        self.emit(f"{label}: {{" if label else "{")
        assigned = _assigned_names(g)
        rename = {}
        inner = self.indent + 1
        view_of = {}
        for p, a in zip(g.params, args):
            if p in views:
                if p in assigned:
                    fail(e, f"{g.name} assigns its row parameter {p}")
                base, offset, length = views[p]
                rename[p] = f"{p}${k}"
                self.shared.lines.append("  " * inner + f"const {p}${k}$o = {offset};")
                view_of[p] = (base, f"{p}${k}$o", length)
                continue
            simple = re.fullmatch(r"[A-Za-z_$][\w$]*", a) is not None or _is_number(a)
            if simple and p not in assigned:
                rename[p] = a
            else:
                rename[p] = f"{p}${k}"
                self.shared.lines.append("  " * inner + f"{'let' if p in assigned else 'const'} "
                                         f"{rename[p]} = {a};")
                d = g.dims.get(p, 0)
                for name, value in zip(self.stride_names(rename[p], d),
                                       self.stride_values(rename[p], d)):
                    self.shared.lines.append("  " * inner + f"const {name} = {value};")
        local_decl = []
        for n in assigned:
            if n not in g.params:
                rename[n] = f"{n}${k}"
                d = g.dims.get(n, 0)
                local_decl.append(f"{rename[n]} = {'null' if d else '0'}")
                local_decl += [f"{st} = 0" for st in self.stride_names(rename[n], d)]
        if local_decl:
            self.shared.lines.append("  " * inner + f"let {', '.join(local_decl)};")
        sub = FunctionWriter(g, False, self.shared, rename, inner, results, label)
        sub.views = view_of
        sub.block(body)
        self.emit("}")
        return results

    # -- expressions: return (code, precedence)
    def expr(self, e: ast.expr) -> tuple[str, int]:
        if isinstance(e, ast.Constant):
            v = e.value
            if isinstance(v, bool):
                return ("true" if v else "false"), PREC["atom"]
            if isinstance(v, int):
                return (str(v) if v >= 0 else f"({v})"), PREC["atom"]
            if isinstance(v, float):
                r = repr(v)
                return (r if v >= 0 else f"({r})"), PREC["atom"]
            fail(e, f"constant {v!r} is not a number")
        if isinstance(e, ast.Name):
            return self.name_load(e), PREC["atom"]
        if isinstance(e, ast.Attribute):
            return self.attribute(e), PREC["atom"]
        if isinstance(e, ast.BinOp):
            return self.binop(e)
        if isinstance(e, ast.UnaryOp):
            operand = self.wrap(e.operand, PREC["unary"])
            if isinstance(e.op, ast.USub):
                return f"-{operand}", PREC["unary"]
            if isinstance(e.op, ast.UAdd):
                return f"+{operand}", PREC["unary"]
            if isinstance(e.op, ast.Not):
                return f"!{operand}", PREC["unary"]
            fail(e, f"unary operator {type(e.op).__name__} is not supported")
        if isinstance(e, ast.BoolOp):
            op = "&&" if isinstance(e.op, ast.And) else "||"
            parts = [self.wrap(v, PREC[op] + 1) for v in e.values]
            return f" {op} ".join(parts), PREC[op]
        if isinstance(e, ast.Compare):
            return self.compare(e)
        if isinstance(e, ast.IfExp):
            return (f"({self.wrap(e.test, 2)} ? {self.wrap(e.body, 2)} : "
                    f"{self.wrap(e.orelse, 2)})"), PREC["atom"]
        if isinstance(e, ast.Call):
            return self.call(e)
        if isinstance(e, ast.Subscript):
            return self.subscript(e), PREC["atom"]
        fail(e, f"expression {type(e).__name__} is not supported")

    def wrap(self, e: ast.expr, prec: int) -> str:
        code, p = self.expr(e)
        return code if p >= prec else f"({code})"

    def name_load(self, e: ast.Name) -> str:
        n = e.id
        if n in self.views:
            fail(e, f"{n} is a row of {self.views[n][0]}: index it, do not pass it on")
        if self.rename is not None and n in self.rename:
            return self.rename[n]
        if n in self.fn.params or n in self.fn.locals_:
            return self.js_name(n)
        if n in self.info.consts:
            return self.const_ref(self.info, n)
        if n in self.info.funcs:
            fail(e, f"function {n} used as a value")
        if n in ("True", "False", "None"):
            fail(e, f"{n} is not supported")
        fail(e, f"name {n!r} is not a local, a parameter or a numeric module constant")

    def attribute(self, e: ast.Attribute) -> str:
        if isinstance(e.value, ast.Name):
            base = e.value.id
            if base in NUMPY_ALIASES and e.attr in NP_CONSTS:
                return NP_CONSTS[e.attr]
            if base == "math" and e.attr in NP_CONSTS:
                return NP_CONSTS[e.attr]
            if base in self.info.imports:
                other = self.info.imports[base]
                if e.attr in other.consts:
                    return self.const_ref(other, e.attr)
                fail(e, f"{base}.{e.attr} is not a numeric constant of {other.spec.source}")
        fail(e, f"attribute {ast.unparse(e)} is not supported")

    def binop(self, e: ast.BinOp) -> tuple[str, int]:
        op = e.op
        simple = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
        if type(op) in simple:
            s = simple[type(op)]
            left = self.operand(e.left, PREC[s])
            # left-associative: the right operand needs parentheses at equal precedence
            right = self.operand(e.right, PREC[s] + 1)
            return f"{left} {s} {right}", PREC[s]
        a = self.expr(e.left)[0]
        b = self.expr(e.right)[0]
        if isinstance(op, ast.Mod):
            return f"$np.mod({a}, {b})", PREC["atom"]
        if isinstance(op, ast.FloorDiv):
            return f"$np.floordiv({a}, {b})", PREC["atom"]
        if isinstance(op, ast.Pow):
            r = e.right
            if isinstance(r, ast.Constant) and isinstance(r.value, int) \
                    and not isinstance(r.value, bool):
                return f"$np.ipow({a}, {r.value})", PREC["atom"]
            return f"Math.pow({a}, {b})", PREC["atom"]
        fail(e, f"operator {type(op).__name__} is not supported")

    def operand(self, e: ast.expr, prec: int) -> str:
        """An arithmetic operand; a boolean (``TWO_PI * (w >= pi)``) becomes 1 or 0 explicitly,
        which V8 compiles as a number rather than a generic coercion."""
        negation = isinstance(e, ast.UnaryOp) and isinstance(e.op, ast.Not)
        if isinstance(e, (ast.Compare, ast.BoolOp)) or negation:
            return f"({self.wrap(e, 3)} ? 1 : 0)"
        return self.wrap(e, prec)

    def compare(self, e: ast.Compare) -> tuple[str, int]:
        ops = {ast.Eq: "===", ast.NotEq: "!==", ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">",
               ast.GtE: ">="}
        parts = []
        left = e.left
        for op, right in zip(e.ops, e.comparators):
            if type(op) not in ops:
                fail(e, f"comparison {type(op).__name__} is not supported")
            if len(e.ops) > 1 and not isinstance(right, (ast.Name, ast.Constant)):
                fail(e, "chained comparisons need plain names or numbers in the middle")
            parts.append(f"{self.wrap(left, PREC['cmp'] + 1)} {ops[type(op)]} "
                         f"{self.wrap(right, PREC['cmp'] + 1)}")
            left = right
        if len(parts) == 1:
            return parts[0], PREC["cmp"]
        return " && ".join(f"({p})" for p in parts), PREC["&&"]

    def factor(self, e: ast.expr) -> str:
        """``e`` as the left operand of a product: in parentheses unless it binds tighter."""
        js, prec = self.expr(e)
        return js if prec > PREC["*"] else f"({js})"

    def subscript(self, e: ast.Subscript) -> str:
        v = e.value
        if isinstance(v, ast.Attribute) and v.attr == "shape" and isinstance(v.value, ast.Name):
            name = v.value.id
            k = e.slice.value
            d = self.dims(name)
            if name in self.views:
                return self.views[name][2]
            js = self.js_name(name)
            if d <= 1:
                return f"{js}.length"
            return f"{js}.shape[{k}]"
        if not isinstance(v, ast.Name):
            fail(e, "only named arrays can be indexed")
        parts = _subscript_parts(e)
        name = v.id
        d = self.dims(name)
        idx = [self.expr(p)[0] for p in parts]
        # an index times a stride: a compound index (slot * n + i) in parentheses
        factors = [self.factor(p) for p in parts[:-1]]
        if name in self.views:
            base, offset, _ = self.views[name]
            return f"{base}[{offset} + {idx[0]}]"
        js = self.name_load(v)
        if d <= 1:
            return f"{js}[{idx[0]}]"
        if len(idx) != d:
            fail(e, f"{name} has {d} dimensions: index all of them (got {len(idx)}), or pass "
                    f"the row to a function that is inlined")
        # flat C-order array with a shape property; strides bound at function entry
        terms = [f"{i} * {st}" for i, st in zip(factors, self.stride_names(js, d))]
        return f"{js}[{' + '.join(terms + [idx[-1]])}]"

    def call(self, e: ast.Call, allow_tuple: bool = False) -> tuple[str, int]:
        f = e.func
        for kw in e.keywords:
            if kw.arg is None:
                fail(e, "**kwargs calls are not supported")
        g = _resolve(self.info, f)
        if g is not None:
            if g.ret_arity and not allow_tuple:
                fail(e, f"{g.name} returns a tuple: unpack it in an assignment")
            if _inlined(g):
                results = self.inline_call(e, g)
                return (results[0] if len(results) == 1 else "undefined"), PREC["atom"]
            args = self.call_args(e, g)
            return f"{self.func_ref(g)}({', '.join(args)})", PREC["atom"]
        kw = [k for k in e.keywords if k.arg not in IGNORED_KWARGS]
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
            base, attr = f.value.id, f.attr
            if base in NUMPY_ALIASES and attr in ALLOC_FUNCS:
                if kw:
                    fail(e, f"np.{attr}: keyword {kw[0].arg!r} is not supported")
                a = e.args[0]
                if attr.endswith("_like"):
                    return f"$np.{_camel(attr)}({self.expr(a)[0]})", PREC["atom"]
                if isinstance(a, ast.Tuple):
                    shape = "[" + ", ".join(self.expr(x)[0] for x in a.elts) + "]"
                else:
                    shape = "[" + self.expr(a)[0] + "]"
                return f"$np.{attr}({shape})", PREC["atom"]
            table = NP_FUNCS if base in NUMPY_ALIASES else MATH_FUNCS if base == "math" else {}
            if attr in table:
                if kw:
                    fail(e, f"{base}.{attr}: keyword arguments are not supported")
                args = [self.expr(a)[0] for a in e.args]
                return f"{table[attr]}({', '.join(args)})", PREC["atom"]
            if attr == "copy" and not e.args:
                return f"$np.copy({self.expr(f.value)[0]})", PREC["atom"]
            fail(e, f"call {ast.unparse(f)} is not supported")
        if isinstance(f, ast.Name):
            if e.keywords:
                fail(e, f"{f.id}: keyword arguments are not supported")
            args = [self.expr(a)[0] for a in e.args]
            if f.id == "abs" and len(args) == 1:
                return f"Math.abs({args[0]})", PREC["atom"]
            if f.id in ("min", "max") and len(args) >= 2:
                out = args[0]
                for a in args[1:]:
                    out = f"$np.py{f.id}({out}, {a})"
                return out, PREC["atom"]
            if f.id == "int" and len(args) == 1:
                return f"(Math.trunc({args[0]}) + 0)", PREC["atom"]  # int(-0.5) is 0, not -0
            if f.id == "float" and len(args) == 1:
                return f"(+{self.wrap(e.args[0], PREC['unary'])})", PREC["atom"]
            if f.id == "len" and len(args) == 1:
                return f"{args[0]}.length", PREC["atom"]
            if f.id == "round" and len(args) == 1:
                return f"$np.pyround({args[0]})", PREC["atom"]
        fail(e, f"call {ast.unparse(f)} is not supported")

    def call_tuple(self, e: ast.Call, g: FuncInfo) -> list[str]:
        """Call a tuple-returning function; return JavaScript expressions of its values."""
        if _inlined(g):
            return self.inline_call(e, g)
        self.emit(self.call(e, allow_tuple=True)[0] + ";")
        return [f"$R[{k}]" for k in range(g.ret_arity)]

    def call_args(self, e: ast.Call, g: FuncInfo) -> list[str]:
        out = []
        for a in self.call_arg_nodes(e, g):
            if isinstance(a, ast.Subscript) and isinstance(a.value, ast.Name) \
                    and (self.dims(a.value.id) >= 2 or a.value.id in self.views) \
                    and len(_subscript_parts(a)) < max(1, self.dims(a.value.id)):
                fail(a, f"{g.name} is not inlined: pass it whole arrays, not rows (or list it "
                        f"in inline_functions)")
            out.append(self.expr(a)[0])
        return out

    def call_arg_nodes(self, e: ast.Call, g: FuncInfo) -> list[ast.expr]:
        values: list[ast.expr | None] = list(e.args) + [None] * (len(g.params) - len(e.args))
        if len(e.args) > len(g.params):
            fail(e, f"too many arguments to {g.name}")
        for kw in e.keywords:
            if kw.arg not in g.params:
                fail(e, f"{g.name} has no parameter {kw.arg!r}")
            k = g.params.index(kw.arg)
            if values[k] is not None:
                fail(e, f"{g.name}: {kw.arg} given twice")
            values[k] = kw.value
        n_required = len(g.params) - len(g.defaults)
        while values and values[-1] is None:
            values.pop()
        out = []
        for k, v in enumerate(values):
            if v is None:
                if k < n_required:
                    fail(e, f"{g.name}: missing argument {g.params[k]!r}")
                v = g.defaults[k - n_required]
            out.append(v)
        if len(out) < n_required:
            fail(e, f"{g.name}: missing argument {g.params[len(out)]!r}")
        return out

    def calls_translated(self, e: ast.expr) -> bool:
        return any(isinstance(n, ast.Call) and _resolve(self.info, n.func) is not None
                   for n in ast.walk(e))

    # -- statements
    def block(self, stmts: list[ast.stmt]):
        for s in stmts:
            self.stmt(s)

    def stmt(self, s: ast.stmt):
        if isinstance(s, ast.Expr):
            if isinstance(s.value, ast.Constant) and isinstance(s.value.value, str):
                return  # docstring or comment string
            if isinstance(s.value, ast.Call):
                g = _resolve(self.info, s.value.func)
                if g is not None and _inlined(g):
                    self.inline_call(s.value, g)
                    return
                self.emit(self.call(s.value, allow_tuple=True)[0] + ";")
                return
            fail(s, "expression statements other than calls are not supported")
        if isinstance(s, ast.Assign):
            return self.assign(s)
        if isinstance(s, ast.AugAssign):
            ops = {ast.Add: "+=", ast.Sub: "-=", ast.Mult: "*=", ast.Div: "/="}
            if type(s.op) not in ops:
                fail(s, f"augmented assignment {type(s.op).__name__} is not supported")
            target = self.target(s.target)
            self.emit(f"{target} {ops[type(s.op)]} {self.expr(s.value)[0]};")
            return
        if isinstance(s, ast.Return):
            return self.ret(s)
        if isinstance(s, ast.If):
            self.emit(f"if ({self.expr(s.test)[0]}) {{")
            self.indented(s.body)
            orelse = s.orelse
            while len(orelse) == 1 and isinstance(orelse[0], ast.If):
                pre, code = self.capture(lambda t=orelse[0].test: self.expr(t)[0])
                if pre:  # the test inlines a call: nest it in the else branch
                    break
                self.emit(f"}} else if ({code}) {{")
                self.indented(orelse[0].body)
                orelse = orelse[0].orelse
            if orelse:
                self.emit("} else {")
                self.indented(orelse)
            self.emit("}")
            return
        if isinstance(s, ast.For):
            return self.for_loop(s)
        if isinstance(s, ast.While):
            if s.orelse:
                fail(s, "while ... else is not supported")
            pre, code = self.capture(lambda: self.expr(s.test)[0])
            if not pre:
                self.emit(f"while ({code}) {{")
                self.loop_body(s.body)
            else:  # the test inlines a call: evaluate it at the top of every iteration
                self.emit("while (true) {")
                self.indent += 1
                code = self.expr(s.test)[0]
                self.emit(f"if (!({code})) break;")
                self.indent -= 1
                self.loop_body(s.body)
            self.emit("}")
            return
        if isinstance(s, ast.Break):
            self.emit("break;")
            return
        if isinstance(s, ast.Continue):
            self.emit("continue;")
            return
        if isinstance(s, ast.Pass):
            return
        fail(s, f"statement {type(s).__name__} is not supported")

    def indented(self, stmts):
        self.indent += 1
        self.block(stmts)
        self.indent -= 1

    def loop_body(self, stmts):
        self.indent += 1
        if self.budget and self.depth == 0:
            self.emit("$np.tick();")
        self.depth += 1
        self.block(stmts)
        self.depth -= 1
        self.indent -= 1

    def for_loop(self, s: ast.For):
        if s.orelse:
            fail(s, "for ... else is not supported")
        it = s.iter
        if not (isinstance(it, ast.Call) and isinstance(it.func, ast.Name)
                and it.func.id in ("range", "prange") and not it.keywords
                and 1 <= len(it.args) <= 3):
            fail(s, "only 'for NAME in range(...)' loops are supported")
        if not isinstance(s.target, ast.Name):
            fail(s, "the loop variable must be a plain name")
        for node in ast.walk(ast.Module(body=s.body, type_ignores=[])):
            if isinstance(node, ast.Name) and node.id == s.target.id \
                    and isinstance(node.ctx, ast.Store):
                fail(node, f"the loop variable {s.target.id} is assigned inside its loop")
        args = it.args
        start = "0" if len(args) == 1 else self.expr(args[0])[0]
        stop = self.expr(args[-1] if len(args) == 1 else args[1])[0]
        step = 1
        if len(args) == 3:
            st = args[2]
            neg = isinstance(st, ast.UnaryOp) and isinstance(st.op, ast.USub)
            lit = st.operand if neg else st
            if not (isinstance(lit, ast.Constant) and isinstance(lit.value, int)) or lit.value == 0:
                fail(s, "range step must be a non-zero integer literal")
            step = -lit.value if neg else lit.value
        i = self.new_tmp("i")
        end = self.new_tmp("end")
        cmp = "<" if step > 0 else ">"
        inc = f"{i}++" if step == 1 else f"{i} += {step}"
        self.emit(f"for (let {i} = {start}, {end} = {stop}; {i} {cmp} {end}; {inc}) {{")
        self.indent += 1
        self.emit(f"{self.js_name(s.target.id)} = {i};")
        self.indent -= 1
        self.loop_body(s.body)
        self.emit("}")

    def target(self, t: ast.expr) -> str:
        if isinstance(t, ast.Name):
            return self.js_name(t.id)
        if isinstance(t, ast.Subscript):
            return self.subscript(t)
        fail(t, f"assignment target {type(t).__name__} is not supported")

    def assign(self, s: ast.Assign):
        value = s.value
        if len(s.targets) != 1:
            fail(s, "chained assignment a = b = ... is not supported")
        t = s.targets[0]
        if isinstance(t, ast.Tuple):
            names = t.elts
            if isinstance(value, ast.Call) and (g := _resolve(self.info, value.func)) \
                    and g.ret_arity:
                if g.ret_arity != len(names):
                    fail(s, f"{g.name} returns {g.ret_arity} values, unpacked into {len(names)}")
                if any(self.calls_translated(n) for n in names):
                    fail(s, "unpacking targets must not call functions")
                values = self.call_tuple(value, g)
                for n, v in zip(names, values):
                    if isinstance(n, ast.Name) and n.id == "_":
                        continue
                    self.emit(f"{self.target(n)} = {v};")
                return
            if isinstance(value, ast.Tuple):
                if len(value.elts) != len(names):
                    fail(s, "tuple assignment with different lengths")
                tmps = []
                for v in value.elts:
                    tmp = self.new_tmp()
                    self.emit(f"const {tmp} = {self.expr(v)[0]};")
                    tmps.append(tmp)
                for n, tmp in zip(names, tmps):
                    if not (isinstance(n, ast.Name) and n.id == "_"):
                        self.emit(f"{self.target(n)} = {tmp};")
                return
            fail(s, "tuple unpacking needs a tuple or a call of a tuple-returning function")
        self.emit(f"{self.target(t)} = {self.expr(value)[0]};")
        if isinstance(t, ast.Name) and self.dims(t.id) >= 2:
            self.set_strides(self.js_name(t.id), self.dims(t.id))

    def ret(self, s: ast.Return):
        v = s.value
        arity = self.fn.ret_arity
        if self.results is not None:  # inlined: assign the results, leave the block
            if v is None:
                pass
            elif arity and isinstance(v, ast.Tuple):
                codes = [self.expr(el)[0] for el in v.elts]
                tmps = [self.new_tmp() for _ in codes]
                for tmp, code in zip(tmps, codes):  # all values first: a result may be read
                    self.emit(f"const {tmp} = {code};")
                for r, tmp in zip(self.results, tmps):
                    self.emit(f"{r} = {tmp};")
            elif arity:
                values = self.call_tuple(v, _resolve(self.info, v.func))
                for r, code in zip(self.results, values):
                    self.emit(f"{r} = {code};")
            else:
                self.emit(f"{self.results[0]} = {self.expr(v)[0]};")
            if self.label:
                self.emit(f"break {self.label};")
            return
        if v is None:
            self.emit("return;")
            return
        if arity:
            if isinstance(v, ast.Tuple):
                codes = [self.expr(el)[0] for el in v.elts]
                if any(self.calls_translated(el) for el in v.elts):
                    # a called function may itself unpack a tuple through $R: evaluate first
                    tmps = []
                    for code in codes:
                        tmps.append(self.new_tmp())
                        self.emit(f"const {tmps[-1]} = {code};")
                    codes = tmps
                for k, code in enumerate(codes):
                    self.emit(f"$R[{k}] = {code};")
                self.emit("return;")
                return
            g = _resolve(self.info, v.func)
            values = self.call_tuple(v, g)
            for k, code in enumerate(values):
                if code != f"$R[{k}]":
                    self.emit(f"$R[{k}] = {code};")
            self.emit("return;")
            return
        self.emit(f"return {self.expr(v)[0]};")

    # -- whole function
    def write(self) -> list[str]:
        fn = self.fn
        node = fn.node
        assigned: list[str] = []

        def add(name):
            if name not in fn.params and name not in assigned and name != "_":
                assigned.append(name)

        for sub in _body_nodes(fn):
            if isinstance(sub, ast.Name) and isinstance(sub.ctx, ast.Store):
                add(sub.id)
            elif isinstance(sub, (ast.Global, ast.Nonlocal, ast.FunctionDef, ast.Lambda,
                                  ast.ClassDef, ast.With, ast.Try, ast.Raise, ast.Yield,
                                  ast.ListComp, ast.GeneratorExp, ast.DictComp, ast.SetComp)):
                fail(sub, f"{type(sub).__name__} is not supported")
        fn.locals_ = assigned
        params = []
        n_required = len(fn.params) - len(fn.defaults)
        for k, p in enumerate(fn.params):
            if k >= n_required:
                params.append(f"{self.js_name(p)} = {self.expr(fn.defaults[k - n_required])[0]}")
            else:
                params.append(self.js_name(p))
        doc = ast.get_docstring(node)
        head = []
        if doc:
            head.append("/** " + doc.strip().splitlines()[0] + " */")
        tuple_note = f" Returns {fn.ret_arity} values in $R." if fn.ret_arity else ""
        head.append(f"// {fn.module.spec.source}:{node.lineno} {fn.name}.{tuple_note}")
        head.append(f"export function {fn.name}({', '.join(params)}) {{")
        if assigned:
            decl = []
            for n in assigned:
                decl.append(f"{self.js_name(n)} = {'null' if self.dims(n) else '0'}")
                decl += [f"{st} = 0" for st in self.stride_names(self.js_name(n), self.dims(n))]
            self.emit(f"let {', '.join(decl)};")
        for p in fn.params:
            if self.dims(p) >= 2:
                self.set_strides(self.js_name(p), self.dims(p), "const ")
        self.block(node.body)
        return head + self.lines + ["}"]


def _is_number(code: str) -> bool:
    try:
        float(code.strip("()"))
        return True
    except ValueError:
        return code in ("Infinity", "Math.PI")


def _camel(name: str) -> str:
    a, b = name.split("_")
    return a + b.capitalize()


def digest_of(*paths: Path) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(p.read_bytes())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()


def generate(specs: tuple = MODULES, root: Path = ROOT) -> dict[str, str]:
    """Return ``{target file name: JavaScript text}`` for every module of ``specs``.

    Raises SystemExit with ``file:line: message`` on a construct outside the subset.
    """
    known: dict[str, ModuleInfo] = {}
    modules = []
    for spec in specs:
        info = load_module(spec, known, root)
        known[Path(spec.source).stem] = info
        modules.append(info)
    try:
        select_functions(modules)
        infer_returns(modules)
        infer_dims(modules)
        out = {}
        for info in modules:
            out[info.spec.target] = _module_text(info)
        return out
    except Unsupported as exc:
        where = ""
        for info in modules:
            if exc.node is not None and _contains(info.tree, exc.node):
                where = f"{info.spec.source}:{exc.node.lineno}: "
        raise SystemExit(f"jsgen: {where}{exc}") from None


def _contains(tree, node) -> bool:
    return any(n is node for n in ast.walk(tree))


def _module_text(info: ModuleInfo) -> str:
    spec = info.spec
    digest = digest_of(info.path)
    lines = [f"// generated by tools/jsgen.py from {spec.source}; do not edit.",
             f"// source sha256 (with the generator): {digest}",
             "// Regenerate with `python tools/jsgen.py` (or `make js`).",
             'import * as $np from "./runtime.mjs";',
             'import { $R } from "./runtime.mjs";']
    for alias, other in info.imports.items():
        lines.append(f'import * as {alias} from "./{other.spec.target}";')
    lines.append("")
    for name, value in info.consts.items():
        w = FunctionWriter(FuncInfo(name, ast.FunctionDef(), info, [], [], True), False)
        lines.append(f"export const {name} = {_literal(info.values[name])};"
                     + ("" if isinstance(value, ast.Constant) else f"  // {ast.unparse(value)}"))
    missing = [name for name in spec.switches if name not in info.consts]
    if missing:
        raise SystemExit(f"jsgen: {spec.source} has no module constant {', '.join(missing)}")
    if spec.switches:
        items = ", ".join(f"{name}: {_literal(info.values[name])}" for name in spec.switches)
        lines.append("/** Switches a caller may set for its runs "
                     "(the Python constants' values). */")
        lines.append(f"export const SWITCHES = {{ {items} }};")
    lines.append("")
    refs: dict[str, str] = {}
    body: list[str] = []
    for name in info.selected:
        fn = info.funcs[name]
        w = FunctionWriter(fn, name in spec.budget_in)
        body += w.write()
        body.append("")
        refs.update(w.shared.const_refs)
    for local, ref in sorted(refs.items()):
        lines.append(f"const {local} = {ref};")
    if refs:
        lines.append("")
    return "\n".join(lines + body)


#: The scenario rules (data, not code): exported by ``formation_lib.scenario.engine_schema``.
SCHEMA_TARGET = "scenario.gen.mjs"
SCHEMA_SOURCES = ("formation_lib/_rules.py", "formation_lib/scenario.py",
                  "formation_lib/controllers.py", "formation_lib/motions.py",
                  "formation_lib/realism.py")


def schema_module(root: Path = ROOT) -> str:
    """The engine's scenario rules, ``export const SCHEMA = {...}``, from the Python tables."""
    import json
    sys.path.insert(0, str(root))
    try:
        from formation_lib.scenario import engine_schema
    finally:
        sys.path.pop(0)
    # allow_nan: a default of no limit is inf, JavaScript's Infinity (this is a module, not JSON)
    data = json.dumps(engine_schema(), indent=1, allow_nan=True, sort_keys=False)
    return "\n".join([
        f"// generated by tools/jsgen.py from {', '.join(SCHEMA_SOURCES)}; do not edit.",
        "// Regenerate with `python tools/jsgen.py` (or `make js`).",
        "// The scenario rules of formation_lib._rules with the dataclasses' defaults.",
        f"export const SCHEMA = {data};", ""])


#: Plain-Python rules translated by tools/pyjs.py (the scenario's code that is not data).
DYN_MODULES = (
    pyjs.DynModule("formation_lib/_rules.py", "rules.gen.mjs",
                   ("number_message", "column_value", "fill_row"),
                   errors={"ValueError": ("./py.mjs", "ValueError")}),
    pyjs.DynModule("formation_lib/_checks.py", "checks.gen.mjs",
                   ("whole_steps", "check_rate", "check_delay", "nesting", "check_leaders",
                    "topological", "finite", "piecewise_segments", "check_ratio",
                    "check_wheel", "robot_name", "layer_rate", "layer_resolved",
                    "unresolved_layer_message", "sampled_layer_rate", "sampled_layer_limit",
                    "sampled_layer_stable", "unstable_sampled_layer_message",
                    "check_separation"),
                   errors={"ScenarioError": ("./scenario.mjs", "ScenarioInvalid"),
                           "ParameterError": ("./scenario.mjs", "ScenarioInvalid")},
                   shared={"MESSAGES": ("./rules.gen.mjs", "formation_lib._rules")}),
    pyjs.DynModule("formation_lib/metrics.py", "metric_args.gen.mjs",
                   ("bearing_band_reference", "_band_width"),
                   errors={"ParameterError": (None, "RangeError")},
                   modules={"core": "./metrics.gen.mjs"}),
)


def dyn_modules(root: Path = ROOT) -> dict[str, str]:
    """``{target: JavaScript}`` of the plain-Python modules (``DYN_MODULES``)."""
    sys.path.insert(0, str(root))
    try:
        out = {}
        for spec in DYN_MODULES:
            try:
                body = pyjs.translate(spec, root)
            except pyjs.Unsupported as exc:
                line = getattr(exc.node, "lineno", None)
                where = f"{spec.source}:{line}: " if line else f"{spec.source}: "
                raise SystemExit(f"jsgen: {where}{exc}") from None
            out[spec.target] = "\n".join([
                f"// generated by tools/jsgen.py (tools/pyjs.py) from {spec.source}; do not edit.",
                f"// source sha256 (with the generator): "
                f"{digest_of(root / spec.source, Path(pyjs.__file__))}",
                "// Regenerate with `python tools/jsgen.py` (or `make js`).", body])
        return out
    finally:
        sys.path.pop(0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if a generated module differs from a fresh translation")
    args = parser.parse_args(argv)
    texts = generate()
    texts[SCHEMA_TARGET] = schema_module()
    texts.update(dyn_modules())
    stale = []
    for target, text in texts.items():
        path = OUT_DIR / target
        old = path.read_text(encoding="utf-8") if path.is_file() else None
        if old != text:
            stale.append(target)
            if not args.check:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text, encoding="utf-8")
    if args.check:
        if stale:
            print(f"jsgen: stale generated modules: {', '.join(stale)}; run "
                  f"`python tools/jsgen.py` (make js)", file=sys.stderr)
            return 1
        print("jsgen: generated modules are up to date")
        return 0
    for target in texts:
        state = "written" if target in stale else "unchanged"
        print(f"jsgen: {(OUT_DIR / target).relative_to(ROOT)} {state}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
