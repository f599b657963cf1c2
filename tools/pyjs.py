"""Translate plain (not numba) Python validation functions to JavaScript (ES modules).

``tools/jsgen.py`` translates the numba kernel; this module translates the scenario
rules that are code rather than data: the cross-field checks, the leader tree and the
kernel parameter rows (``formation_lib/_checks.py``, ``formation_lib/_rules.py``). Python
runs these functions; the engine runs their translation, so a rule is written once.

The subset, and what each construct becomes (helpers of ``engine/py.mjs``, ``$py``):

* numbers, strings, ``None``/``True``/``False``; lists and tuples (arrays), dict and set
  displays and comprehensions (``Map``, ``Set``), list comprehensions and generator
  arguments (arrays), ``lambda`` (arrow functions);
* ``a + b`` is ``$py.add`` (numbers add, strings and lists concatenate); ``- * /`` are
  JavaScript's; ``%`` and ``//`` floor as Python's; ``==``/``!=``/``is`` compare
  scalars (``===``); ``in`` is ``$py.contains`` (own keys of a JSON object only);
* ``x[k]`` and ``x[k] = v`` are ``$py.getitem``/``$py.setitem`` (negative indices, a
  missing key raises); ``x[a:b]`` is ``$py.slice``; ``x.attr`` is a property;
* conditions take Python's truth (``$py.bool``: an empty list is false, NaN true);
  ``and``/``or``/``not`` appear in conditions only, where they give booleans;
* f-strings: ``{x!r}`` is ``$py.repr``, ``{x:.3g}`` is ``$py.format``, ``{x}`` is
  ``$py.str``; ``template.format(name=...)`` is ``$py.formatMap``;
* the builtins and methods in ``BUILTINS``/``METHODS``; ``math.ceil/floor/isfinite``;
  ``unicodedata.category`` and ``normalize`` (the engine's Unicode version may differ);
* ``def`` with positional parameters and constant defaults, ``if``/``elif``/``else``,
  ``for`` (with tuple targets), ``while``, ``break``, ``continue``, ``return``,
  ``raise E(message)`` (``throw new E(message)``, ``E`` from ``errors``);
* ``alias.f(...)`` of a module the kernel translation already writes (``modules``: the
  numba metric core, ``metrics.gen.mjs``) calls its translation.

A JSON number does not say whether it was written ``1`` or ``1.0``: ``isinstance(x, int)``
is true of a whole number, and ``repr`` prints it without ``.0``. Module constants the
functions read are written as data, with the values Python holds. Anything else stops the
translation with ``file:line: message``.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import json
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class DynModule:
    """One Python source whose named functions are translated to one JavaScript module."""

    source: str                  # path relative to ROOT
    target: str                  # file name in the engine's folder
    functions: tuple             # names of the translated functions
    errors: dict = field(default_factory=dict)  # Python exception -> (JS module, JS name)
    modules: dict = field(default_factory=dict)  # imported module alias -> translated JS module
    # constant imported from another translated module -> (its JS module, its Python module):
    # imported in JavaScript too, not written a second time
    shared: dict = field(default_factory=dict)


JS_RESERVED = {"arguments", "await", "break", "case", "catch", "class", "const", "continue",
               "default", "delete", "do", "else", "enum", "export", "extends", "false",
               "finally", "for", "function", "if", "import", "in", "instanceof", "let", "new",
               "null", "return", "super", "switch", "this", "throw", "true", "try", "typeof",
               "var", "void", "while", "with", "yield", "Math", "Number", "Object", "Map",
               "Set", "Array", "String", "Infinity", "NaN", "undefined"}

#: Builtin -> JavaScript function.
BUILTINS = {"len": "$py.len", "abs": "Math.abs", "round": "$py.round", "int": "$py.int",
            "float": "$py.float", "repr": "$py.repr", "str": "$py.str", "sorted": "$py.sorted",
            "reversed": "$py.reversed", "enumerate": "$py.enumerate", "range": "$py.range",
            "list": "$py.list", "tuple": "$py.list", "set": "$py.set", "max": "$py.max",
            "min": "$py.min", "format": "$py.format", "any": "$py.any", "isinstance": None}
MATH = {"ceil": "Math.ceil", "floor": "Math.floor", "isfinite": "Number.isFinite",
        "sqrt": "Math.sqrt", "sin": "Math.sin"}
UNICODEDATA = {"category": "$py.category", "normalize": "$py.normalize"}
#: Method -> (JavaScript helper taking the object first, or ".name" for the method itself).
METHODS = {"append": ".push", "add": ".add", "pop": ".pop", "update": "$py.update",
           "extend": "$py.extend", "index": "$py.indexOf", "join": "$py.join",
           "values": "$py.values", "format": "$py.formatMap"}
TYPES = {"str", "int", "float", "bool", "list", "tuple", "dict", "set", "Mapping", "Real"}
COMPARE = {ast.Eq: "===", ast.NotEq: "!==", ast.Is: "===", ast.IsNot: "!==", ast.Lt: "<",
           ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">="}
BINOPS = {ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}


class Unsupported(Exception):
    """A construct outside the subset."""

    def __init__(self, node: ast.AST | None, message: str):
        super().__init__(message)
        self.node = node


def fail(node, message: str):
    raise Unsupported(node, message)


def js_name(name: str) -> str:
    return name + "$" if name in JS_RESERVED else name


def _assigned(target: ast.expr, out: set):
    if isinstance(target, ast.Name):
        out.add(target.id)
    elif isinstance(target, (ast.Tuple, ast.List)):
        for t in target.elts:
            _assigned(t, out)


def _is_boolean(e: ast.expr) -> bool:
    """Whether ``e`` is a bool in Python: then ``and``/``or`` give the same value in both."""
    if isinstance(e, ast.BoolOp):
        return all(_is_boolean(v) for v in e.values)
    if isinstance(e, ast.UnaryOp):
        return isinstance(e.op, ast.Not)
    if isinstance(e, ast.Call):
        return isinstance(e.func, ast.Name) and e.func.id == "isinstance"
    return isinstance(e, ast.Compare) or (isinstance(e, ast.Constant)
                                          and isinstance(e.value, bool))


class Writer:
    """JavaScript of one function."""

    def __init__(self, fn: ast.FunctionDef, module: DynModule, funcs: set, consts: set):
        self.fn, self.module, self.funcs, self.consts = fn, module, funcs, consts
        self.out: list[str] = []
        self.depth = 1
        self.locals = {a.arg for a in fn.args.args}
        self.used_consts: set[str] = set()

    # ------------------------------------------------------------ statements
    def write(self) -> list[str]:
        fn = self.fn
        if fn.args.vararg or fn.args.kwarg or fn.args.kwonlyargs or fn.args.posonlyargs:
            fail(fn, f"{fn.name}: only positional parameters are translated")
        body = fn.body
        doc = ast.get_docstring(fn)
        if doc:
            body = body[1:]
        declared = set()
        for node in ast.walk(fn):
            if isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
                for t in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                    _assigned(t, declared)
            elif isinstance(node, ast.For):
                _assigned(node.target, declared)
        declared -= self.locals
        self.locals |= declared
        defaults = [None] * (len(fn.args.args) - len(fn.args.defaults)) + fn.args.defaults
        params = [js_name(a.arg) + ("" if d is None else f" = {self.expr(d)}")
                  for a, d in zip(fn.args.args, defaults)]
        head = [f"/** {doc.splitlines()[0]} */"] if doc else []
        head.append(f"export function {fn.name}({', '.join(params)}) {{")
        if declared:
            self.emit(f"let {', '.join(js_name(n) for n in sorted(declared))};")
        self.block(body)
        return head + self.out + ["}"]

    def emit(self, text: str):
        self.out.append("  " * self.depth + text)

    def block(self, stmts):
        for s in stmts:
            self.stmt(s)

    def indented(self, stmts):
        self.depth += 1
        self.block(stmts)
        self.depth -= 1

    def stmt(self, s: ast.stmt):
        if isinstance(s, ast.Return):
            self.emit("return;" if s.value is None else f"return {self.expr(s.value)};")
        elif isinstance(s, ast.Assign):
            if len(s.targets) != 1:
                fail(s, "chained assignment is not translated")
            self.assign(s.targets[0], s.value)
        elif isinstance(s, ast.AnnAssign):
            if s.value is None:
                fail(s, "a declaration without a value is not translated")
            self.assign(s.target, s.value)
        elif isinstance(s, ast.AugAssign):
            self.assign(s.target, ast.BinOp(s.target, s.op, s.value))
        elif isinstance(s, ast.Expr):
            if not isinstance(s.value, ast.Call):
                fail(s, "only calls are translated as statements")
            self.emit(f"{self.expr(s.value)};")
        elif isinstance(s, ast.If):
            self.emit(f"if ({self.test(s.test)}) {{")
            self.indented(s.body)
            orelse = s.orelse
            while len(orelse) == 1 and isinstance(orelse[0], ast.If):
                self.emit(f"}} else if ({self.test(orelse[0].test)}) {{")
                self.indented(orelse[0].body)
                orelse = orelse[0].orelse
            if orelse:
                self.emit("} else {")
                self.indented(orelse)
            self.emit("}")
        elif isinstance(s, ast.While):
            if s.orelse:
                fail(s, "while ... else is not translated")
            self.emit(f"while ({self.test(s.test)}) {{")
            self.indented(s.body)
            self.emit("}")
        elif isinstance(s, ast.For):
            if s.orelse:
                fail(s, "for ... else is not translated")
            self.emit(f"for ({self.target(s.target)} of $py.iter({self.expr(s.iter)})) {{")
            self.indented(s.body)
            self.emit("}")
        elif isinstance(s, ast.Raise):
            exc = s.exc
            if not (isinstance(exc, ast.Call) and isinstance(exc.func, ast.Name)
                    and exc.func.id in self.module.errors and len(exc.args) == 1
                    and not exc.keywords):
                fail(s, f"raise must be one of {sorted(self.module.errors)}(message)")
            self.emit(f"throw new {self.module.errors[exc.func.id][1]}({self.expr(exc.args[0])});")
        elif isinstance(s, ast.Break):
            self.emit("break;")
        elif isinstance(s, ast.Continue):
            self.emit("continue;")
        elif isinstance(s, ast.Pass):
            pass
        else:
            fail(s, f"{type(s).__name__} statements are not translated")

    def target(self, t: ast.expr) -> str:
        if isinstance(t, ast.Name):
            return js_name(t.id)
        if isinstance(t, (ast.Tuple, ast.List)):
            return "[" + ", ".join(self.target(e) for e in t.elts) + "]"
        fail(t, "only names and tuples of names are loop or unpacking targets")

    def assign(self, t: ast.expr, value: ast.expr):
        if isinstance(t, ast.Subscript):
            if isinstance(t.slice, ast.Slice):
                fail(t, "slice assignment is not translated")
            self.emit(f"$py.setitem({self.expr(t.value)}, {self.expr(t.slice)}, "
                      f"{self.expr(value)});")
        elif isinstance(t, ast.Attribute):
            self.emit(f"{self.expr(t.value)}.{t.attr} = {self.expr(value)};")
        else:
            self.emit(f"{self.target(t)} = {self.expr(value)};")

    # ------------------------------------------------------------ expressions
    def test(self, e: ast.expr) -> str:
        """A condition: a JavaScript boolean with Python's truth."""
        if isinstance(e, ast.BoolOp):
            op = " && " if isinstance(e.op, ast.And) else " || "
            return "(" + op.join(self.test(v) for v in e.values) + ")"
        if isinstance(e, ast.UnaryOp) and isinstance(e.op, ast.Not):
            return f"!{self.test(e.operand)}"
        if isinstance(e, ast.Compare) or (isinstance(e, ast.Call) and isinstance(e.func, ast.Name)
                                          and e.func.id == "isinstance"):
            return self.expr(e)
        if isinstance(e, ast.Constant) and isinstance(e.value, bool):
            return self.expr(e)
        return f"$py.bool({self.expr(e)})"

    def expr(self, e: ast.expr) -> str:
        if isinstance(e, ast.Constant):
            v = e.value
            if v is None:
                return "null"
            if isinstance(v, bool):
                return "true" if v else "false"
            if isinstance(v, float) and v == float("inf"):  # a literal like 1e999
                return "Infinity"
            if isinstance(v, (int, float)):
                return repr(v) if v >= 0 else f"({v!r})"
            if isinstance(v, str):
                return json.dumps(v)
            fail(e, f"constant {v!r} is not translated")
        if isinstance(e, ast.Name):
            return self.name(e)
        if isinstance(e, ast.Attribute):
            if isinstance(e.value, ast.Name) and e.value.id == "math":
                consts = {"pi": "Math.PI", "inf": "Infinity", "nan": "NaN"}
                if e.attr not in consts:
                    fail(e, f"math.{e.attr} is not translated")
                return consts[e.attr]
            return f"{self.expr(e.value)}.{e.attr}"
        if isinstance(e, ast.Subscript):
            if isinstance(e.slice, ast.Slice):
                if e.slice.step is not None:
                    fail(e, "a slice with a step is not translated")
                lo = "null" if e.slice.lower is None else self.expr(e.slice.lower)
                hi = "null" if e.slice.upper is None else self.expr(e.slice.upper)
                return f"$py.slice({self.expr(e.value)}, {lo}, {hi})"
            return f"$py.getitem({self.expr(e.value)}, {self.expr(e.slice)})"
        if isinstance(e, ast.BinOp):
            a, b = self.expr(e.left), self.expr(e.right)
            if isinstance(e.op, ast.Add):
                return f"$py.add({a}, {b})"
            if isinstance(e.op, ast.Mod):
                return f"$np.mod({a}, {b})"
            if isinstance(e.op, ast.FloorDiv):
                return f"$np.floordiv({a}, {b})"
            if isinstance(e.op, ast.Pow):
                return f"Math.pow({a}, {b})"
            if type(e.op) not in BINOPS:
                fail(e, f"operator {type(e.op).__name__} is not translated")
            return f"({a} {BINOPS[type(e.op)]} {b})"
        if isinstance(e, ast.UnaryOp):
            if isinstance(e.op, ast.USub):
                return f"(-{self.expr(e.operand)})"
            if isinstance(e.op, ast.Not):
                return self.test(e)
            fail(e, f"unary {type(e.op).__name__} is not translated")
        if isinstance(e, ast.Compare):
            if len(e.ops) != 1:
                fail(e, "chained comparisons are not translated")
            op, right = e.ops[0], e.comparators[0]
            a, b = self.expr(e.left), self.expr(right)
            if isinstance(op, ast.In):
                return f"$py.contains({b}, {a})"
            if isinstance(op, ast.NotIn):
                return f"!$py.contains({b}, {a})"
            return f"({a} {COMPARE[type(op)]} {b})"
        if isinstance(e, ast.BoolOp):
            if not _is_boolean(e):
                fail(e, "and/or of values other than comparisons are translated in conditions "
                        "only (Python's operand result would differ)")
            return self.test(e)
        if isinstance(e, ast.IfExp):
            return f"({self.test(e.test)} ? {self.expr(e.body)} : {self.expr(e.orelse)})"
        if isinstance(e, (ast.Tuple, ast.List)):
            return "[" + ", ".join(self.expr(x) for x in e.elts) + "]"
        if isinstance(e, ast.Set):
            return "new Set([" + ", ".join(self.expr(x) for x in e.elts) + "])"
        if isinstance(e, ast.Dict):
            if any(k is None for k in e.keys):
                fail(e, "** in a dict display is not translated")
            pairs = ", ".join(f"[{self.expr(k)}, {self.expr(v)}]" for k, v in zip(e.keys, e.values))
            return f"new Map([{pairs}])"
        if isinstance(e, (ast.ListComp, ast.GeneratorExp, ast.SetComp, ast.DictComp)):
            return self.comprehension(e)
        if isinstance(e, ast.Lambda):
            return self.lambda_(e.args, e.body)
        if isinstance(e, ast.JoinedStr):
            parts = []
            for v in e.values:
                if isinstance(v, ast.Constant):
                    parts.append(json.dumps(v.value))
                else:
                    parts.append(self.formatted(v))
            return "(" + " + ".join(parts) + ")" if len(parts) > 1 else parts[0]
        if isinstance(e, ast.Call):
            return self.call(e)
        fail(e, f"{type(e).__name__} expressions are not translated")

    def name(self, e: ast.Name) -> str:
        if e.id in self.locals:
            return js_name(e.id)
        if e.id in self.funcs or e.id in self.module.modules:
            return e.id
        if e.id in self.consts:
            self.used_consts.add(e.id)
            return e.id
        fail(e, f"name {e.id!r} is neither a local, a translated function nor a constant")

    def formatted(self, v: ast.FormattedValue) -> str:
        x = self.expr(v.value)
        if v.conversion == ord("r"):
            x = f"$py.repr({x})"
        elif v.conversion not in (-1, ord("s")):
            fail(v, "only !r and !s conversions are translated")
        if v.format_spec is None:
            return x if v.conversion == ord("r") else f"$py.str({x})"
        spec = v.format_spec
        if not all(isinstance(p, ast.Constant) for p in spec.values):
            fail(v, "a computed format spec is not translated")
        return f"$py.format({x}, {json.dumps(''.join(p.value for p in spec.values))})"

    def lambda_(self, args: ast.arguments, body: ast.expr, params: list | None = None) -> str:
        saved = set(self.locals)
        names = params if params is not None else [a.arg for a in args.args]
        self.locals |= set(names)
        text = f"({', '.join(js_name(n) for n in names)}) => {self.expr(body)}"
        self.locals = saved
        return text

    def comprehension(self, e) -> str:
        if len(e.generators) != 1 or e.generators[0].is_async:
            fail(e, "only comprehensions of one 'for' are translated")
        gen = e.generators[0]
        bound: set = set()
        _assigned(gen.target, bound)
        saved = set(self.locals)
        self.locals |= bound
        param = self.target(gen.target)
        keep = f"({param}) => " + (" && ".join(self.test(c) for c in gen.ifs) or "true")
        if isinstance(e, ast.DictComp):
            value = f"[{self.expr(e.key)}, {self.expr(e.value)}]"
        else:
            value = self.expr(e.elt)
        self.locals = saved
        items = f"$py.comp({self.expr(gen.iter)}, {keep}, ({param}) => {value})"
        if isinstance(e, ast.DictComp):
            return f"new Map({items})"
        if isinstance(e, ast.SetComp):
            return f"new Set({items})"
        return items

    def call(self, e: ast.Call) -> str:
        f = e.func
        plain = not (isinstance(f, ast.Name) and f.id == "isinstance")
        args = [self.expr(a) for a in (e.args if plain else e.args[:1])]
        if isinstance(f, ast.Name) and f.id in self.funcs:
            if e.keywords:
                fail(e, "keyword arguments of translated functions are not translated")
            return f"{f.id}({', '.join(args)})"
        if isinstance(f, ast.Name) and f.id in BUILTINS and f.id not in self.locals:
            if f.id == "isinstance":
                types = e.args[1].elts if isinstance(e.args[1], ast.Tuple) else [e.args[1]]
                names = [t.id for t in types if isinstance(t, ast.Name) and t.id in TYPES]
                if len(names) != len(types):
                    fail(e, f"isinstance is translated for the types {sorted(TYPES)}")
                return f"$py.isinstance({args[0]}, {json.dumps(names)})"
            if f.id == "sorted":
                key = [k for k in e.keywords if k.arg == "key"]
                if len(e.keywords) != len(key):
                    fail(e, "sorted() takes key= only")
                args += [self.expr(k.value) for k in key]
            elif e.keywords:
                fail(e, f"{f.id}() with keyword arguments is not translated")
            if f.id == "round" and len(args) != 1:
                fail(e, "round() with digits is not translated")
            return f"{BUILTINS[f.id]}({', '.join(args)})"
        if isinstance(f, ast.Attribute):
            if isinstance(f.value, ast.Name) and f.value.id == "math":
                if f.attr not in MATH:
                    fail(e, f"math.{f.attr} is not translated")
                return f"{MATH[f.attr]}({', '.join(args)})"
            if isinstance(f.value, ast.Name) and f.value.id == "unicodedata":
                if f.attr not in UNICODEDATA:
                    fail(e, f"unicodedata.{f.attr} is not translated")
                return f"{UNICODEDATA[f.attr]}({', '.join(args)})"
            if isinstance(f.value, ast.Name) and f.value.id in self.module.modules:
                return f"{f.value.id}.{f.attr}({', '.join(args)})"  # a translated module's
            if f.attr not in METHODS:
                fail(e, f"method .{f.attr}() is not translated")
            obj = self.expr(f.value)
            if f.attr == "format":
                if e.args or any(k.arg is None for k in e.keywords):
                    fail(e, "str.format is translated with named fields only")
                fields = ", ".join(f"{json.dumps(k.arg)}: {self.expr(k.value)}"
                                   for k in e.keywords)
                return f"$py.formatMap({obj}, {{ {fields} }})"
            if e.keywords:
                fail(e, f".{f.attr}() with keyword arguments is not translated")
            js = METHODS[f.attr]
            if js.startswith("."):
                return f"{obj}{js}({', '.join(args)})"
            return f"{js}({', '.join([obj] + args)})"
        fail(e, f"call of {ast.unparse(f)} is not translated")


def _constant_value(value):
    """A module constant as JSON-ready data (tuples as lists, sets refused)."""
    if isinstance(value, dict):
        return {str(k): _constant_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_constant_value(v) for v in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise Unsupported(None, f"constant of type {type(value).__name__} is not translated")


def _load(path: Path, source: str, root: Path):
    """The Python module itself (its constants are written with the values Python holds)."""
    if (root / Path(source).parts[0] / "__init__.py").is_file():  # in a package: by name
        return importlib.import_module(source[:-3].replace("/", "."))
    loader = importlib.util.spec_from_file_location(f"pyjs_{path.stem}", path)
    module = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(module)
    return module


def translate(spec: DynModule, root: Path = ROOT) -> str:
    """The JavaScript module of ``spec``'s functions (and the constants they read)."""
    path = root / spec.source
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text, filename=str(path))
    defs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    missing = [n for n in spec.functions if n not in defs]
    if missing:
        raise Unsupported(None, f"{spec.source}: no function {', '.join(missing)}")
    module = _load(path, spec.source, root)
    consts = {n for n, v in vars(module).items()
              if not n.startswith("__") and not callable(v) and not isinstance(v, type)
              and not hasattr(v, "__path__") and type(v).__name__ != "module"}
    body, used = [], set()
    for name in spec.functions:
        w = Writer(defs[name], spec, set(spec.functions), consts)
        body += w.write() + [""]
        used |= w.used_consts
    lines = ['import * as $py from "./py.mjs";', 'import * as $np from "./runtime.mjs";']
    imports: dict[str, list[str]] = {}
    for js_module, js in spec.errors.values():
        if js_module is not None:
            imports.setdefault(js_module, []).append(js)
    for js_module, names in sorted(imports.items()):
        lines.append(f"import {{ {', '.join(sorted(set(names)))} }} from \"{js_module}\";")
    for alias, js_module in sorted(spec.modules.items()):
        lines.append(f"import * as {alias} from \"{js_module}\";")
    for name, (js_module, py_module) in sorted(spec.shared.items()):
        if getattr(module, name) is not getattr(importlib.import_module(py_module), name, None):
            raise Unsupported(None, f"{spec.source}: {name} is not {py_module}.{name}")
        if name in used:
            lines.append(f"import {{ {name} }} from \"{js_module}\";")
    lines.append("")
    for name in sorted(used - set(spec.shared)):
        data = json.dumps(_constant_value(getattr(module, name)), indent=1, ensure_ascii=True,
                          allow_nan=True)
        lines.append(f"export const {name} = {data};")
    return "\n".join(lines + [""] + body)
