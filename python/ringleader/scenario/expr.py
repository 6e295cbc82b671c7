"""Safe compiler for force-program expressions (never ``eval``).

An expression such as ``"8*sin(x/4)"`` is parsed with :func:`ast.parse` and walked against an
explicit whitelist, then compiled to the stack bytecode shared with the C++ core
(``cpp/include/ringleader/expression.hpp``; contract in ``docs/design.md``):

====  =====  ==========================================
 op   name   effect
====  =====  ==========================================
 0    CONST  push operand
 1    VAR    push variable int(operand): 0 x, 1 y, 2 vx, 3 vy, 4 t
 2    ADD    b=pop a=pop push a+b
 3    SUB    push a-b
 4    MUL    push a*b
 5    DIV    push a/b
 6    POW    push a**b
 7    NEG    push -a
 8-14 SIN COS TAN EXP LOG SQRT ABS: push f(a)
====  =====  ==========================================

Allowed: int/float literals, the name ``pi``, the variables ``x y vx vy t``, binary
``+ - * / **``, unary ``-`` and ``+``, and calls of ``sin cos tan exp log sqrt abs`` with exactly
one positional argument. Pure-constant subtrees are folded (unless folding gives a non-finite
value, which is then left for the evaluator to turn into 0). Capacity: at most 64 instructions,
stack depth at most 16, source at most 1000 characters.

:meth:`Expr.evaluate` is a pure-Python reference interpreter with IEEE-754 semantics (as the C++
core: division by zero gives +-inf or NaN, ``log(0)`` gives -inf, ...). A non-finite result
evaluates to 0.0, as in the core; :meth:`Expr.evaluate_raw` returns the raw value.
"""

from __future__ import annotations

import ast
import math
from dataclasses import dataclass
from typing import Union

from .errors import ExprError

__all__ = [
    "Expr",
    "ExprError",
    "compile_expr",
    "MAX_INSTRUCTIONS",
    "MAX_STACK",
    "MAX_SOURCE",
    "CONST",
    "VAR",
    "ADD",
    "SUB",
    "MUL",
    "DIV",
    "POW",
    "NEG",
    "SIN",
    "COS",
    "TAN",
    "EXP",
    "LOG",
    "SQRT",
    "ABS",
    "VARIABLES",
    "FUNCTIONS",
]

MAX_INSTRUCTIONS = 64
MAX_STACK = 16
MAX_SOURCE = 1000

CONST, VAR, ADD, SUB, MUL, DIV, POW, NEG = range(8)
SIN, COS, TAN, EXP, LOG, SQRT, ABS = range(8, 15)

#: variable name -> VAR operand
VARIABLES: dict[str, int] = {"x": 0, "y": 1, "vx": 2, "vy": 3, "t": 4}
#: function name -> opcode
FUNCTIONS: dict[str, int] = {
    "sin": SIN,
    "cos": COS,
    "tan": TAN,
    "exp": EXP,
    "log": LOG,
    "sqrt": SQRT,
    "abs": ABS,
}
_BINOPS: dict[type, int] = {
    ast.Add: ADD,
    ast.Sub: SUB,
    ast.Mult: MUL,
    ast.Div: DIV,
    ast.Pow: POW,
}
_OP_SYMBOL: dict[type, str] = {
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.MatMult: "@",
    ast.LShift: "<<",
    ast.RShift: ">>",
    ast.BitOr: "|",
    ast.BitXor: "^ (use ** for powers)",
    ast.BitAnd: "&",
    ast.Not: "not",
    ast.Invert: "~",
}

Instr = tuple[int, float]


# --------------------------------------------------------------------------------------------
# IEEE-754 arithmetic (what C++ double arithmetic and <cmath> give; Python raises instead)


def _is_odd_integer(b: float) -> bool:
    return math.isfinite(b) and b == math.floor(b) and math.fmod(b, 2.0) != 0.0


def _div(a: float, b: float) -> float:
    if b == 0.0:
        if a == 0.0 or math.isnan(a):
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)
    return a / b


def _pow(a: float, b: float) -> float:
    try:
        return math.pow(a, b)
    except OverflowError:
        if a < 0.0 and _is_odd_integer(b):
            return -math.inf
        return math.inf
    except ValueError:
        if a == 0.0 and b < 0.0:  # pole error: pow(+-0, negative) = +-inf
            if _is_odd_integer(b):
                return math.copysign(math.inf, a)
            return math.inf
        return math.nan  # negative base, non-integer exponent


def _exp(a: float) -> float:
    try:
        return math.exp(a)
    except OverflowError:
        return math.inf


def _log(a: float) -> float:
    if math.isnan(a):
        return a
    if a == 0.0:
        return -math.inf
    if a < 0.0:
        return math.nan
    return math.log(a)


def _sqrt(a: float) -> float:
    if math.isnan(a) or a < 0.0:
        return math.nan
    return math.sqrt(a)


def _trig(f):
    def g(a: float) -> float:
        try:
            return f(a)
        except ValueError:  # sin(inf) etc.
            return math.nan

    return g


_UNARY = {
    NEG: lambda a: -a,
    SIN: _trig(math.sin),
    COS: _trig(math.cos),
    TAN: _trig(math.tan),
    EXP: _exp,
    LOG: _log,
    SQRT: _sqrt,
    ABS: abs,
}
_BINARY = {
    ADD: lambda a, b: a + b,
    SUB: lambda a, b: a - b,
    MUL: lambda a, b: a * b,
    DIV: _div,
    POW: _pow,
}


# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Expr:
    """A compiled force-program component: its source text and its bytecode."""

    source: str
    code: tuple[tuple[int, float], ...]

    def evaluate_raw(self, x: float, y: float, vx: float, vy: float, t: float) -> float:
        """Run the bytecode; return the raw IEEE result (may be inf or NaN)."""
        variables = (float(x), float(y), float(vx), float(vy), float(t))
        stack: list[float] = []
        for op, arg in self.code:
            if op == CONST:
                stack.append(float(arg))
            elif op == VAR:
                stack.append(variables[int(arg)])
            elif op in _BINARY:
                b = stack.pop()
                a = stack.pop()
                stack.append(_BINARY[op](a, b))
            elif op in _UNARY:
                stack.append(_UNARY[op](stack.pop()))
            else:
                raise ValueError(f"bad opcode {op}")
        if len(stack) != 1:
            raise ValueError("malformed program: stack does not end with one value")
        return stack[0]

    def evaluate(self, x: float, y: float, vx: float, vy: float, t: float) -> float:
        """Run the bytecode; a non-finite result gives 0.0 (the core's rule)."""
        r = self.evaluate_raw(x, y, vx, vy, t)
        return r if math.isfinite(r) else 0.0

    @property
    def is_constant(self) -> bool:
        """True if the program is a single CONST (its value does not depend on the state)."""
        return len(self.code) == 1 and self.code[0][0] == CONST

    @property
    def stack_depth(self) -> int:
        return stack_depth(self.code)


def stack_depth(code) -> int:
    """Maximum stack depth reached by ``code``."""
    depth = 0
    peak = 0
    for op, _ in code:
        if op in (CONST, VAR):
            depth += 1
        elif op in _BINARY:
            depth -= 1
        peak = max(peak, depth)
    return peak


class _Compiler:
    """Walks a whitelisted AST. Each visit returns either a float (a folded constant) or a
    list of instructions."""

    def visit(self, node: ast.AST):
        if isinstance(node, ast.Expression):
            return self.visit(node.body)
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.BinOp):
            return self.binop(node)
        if isinstance(node, ast.UnaryOp):
            return self.unaryop(node)
        if isinstance(node, ast.Call):
            return self.call(node)
        raise ExprError(f"{_describe(node)} is not allowed")

    def constant(self, node: ast.Constant) -> float:
        v = node.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ExprError(f"constant {v!r} is not allowed (only int and float numbers)")
        try:
            f = float(v)
        except OverflowError:
            raise ExprError(f"number {v} is too large") from None
        if not math.isfinite(f):
            raise ExprError(f"number {v!r} is not finite")
        return f

    def name(self, node: ast.Name):
        if node.id == "pi":
            return math.pi
        if node.id in VARIABLES:
            return [(VAR, float(VARIABLES[node.id]))]
        allowed = ", ".join(["pi", *VARIABLES])
        raise ExprError(f"name {node.id!r} is not allowed (allowed names: {allowed})")

    def binop(self, node: ast.BinOp):
        op = _BINOPS.get(type(node.op))
        if op is None:
            raise ExprError(f"operator {_OP_SYMBOL.get(type(node.op), type(node.op).__name__)} "
                            "is not allowed")
        a = self.visit(node.left)
        b = self.visit(node.right)
        if isinstance(a, float) and isinstance(b, float):
            r = _BINARY[op](a, b)
            if math.isfinite(r):
                return r
        return _emit(a) + _emit(b) + [(op, 0.0)]

    def unaryop(self, node: ast.UnaryOp):
        if isinstance(node.op, ast.UAdd):
            return self.visit(node.operand)
        if not isinstance(node.op, ast.USub):
            raise ExprError(f"operator {_OP_SYMBOL.get(type(node.op), type(node.op).__name__)} "
                            "is not allowed")
        a = self.visit(node.operand)
        if isinstance(a, float):
            return -a
        return a + [(NEG, 0.0)]

    def call(self, node: ast.Call):
        if not isinstance(node.func, ast.Name):
            raise ExprError(f"calling {_describe(node.func)} is not allowed "
                            f"(allowed functions: {', '.join(FUNCTIONS)})")
        fname = node.func.id
        op = FUNCTIONS.get(fname)
        if op is None:
            raise ExprError(f"function {fname!r} is not allowed "
                            f"(allowed functions: {', '.join(FUNCTIONS)})")
        if node.keywords:
            raise ExprError(f"keyword arguments are not allowed ({fname})")
        if len(node.args) != 1:
            raise ExprError(f"{fname} takes exactly one argument ({len(node.args)} given)")
        if isinstance(node.args[0], ast.Starred):
            raise ExprError(f"starred arguments are not allowed ({fname})")
        a = self.visit(node.args[0])
        if isinstance(a, float):
            r = _UNARY[op](a)
            if math.isfinite(r):
                return r
        return _emit(a) + [(op, 0.0)]


def _emit(v) -> list[Instr]:
    if isinstance(v, float):
        return [(CONST, v)]
    return v


_NODE_NAMES = {
    "Attribute": "attribute access",
    "Subscript": "subscript",
    "Lambda": "lambda",
    "IfExp": "conditional expression",
    "Compare": "comparison",
    "BoolOp": "boolean operator",
    "Tuple": "tuple",
    "List": "list",
    "Dict": "dict",
    "Set": "set",
    "ListComp": "comprehension",
    "SetComp": "comprehension",
    "DictComp": "comprehension",
    "GeneratorExp": "generator expression",
    "NamedExpr": "assignment expression",
    "JoinedStr": "f-string",
    "Starred": "starred expression",
    "Await": "await",
    "Yield": "yield",
    "YieldFrom": "yield",
    "Slice": "slice",
}


def _describe(node: ast.AST) -> str:
    return _NODE_NAMES.get(type(node).__name__, type(node).__name__)


def compile_expr(src: Union[str, int, float]) -> Expr:
    """Compile an expression (a string, or a TOML number) to an :class:`Expr`.

    Raises :class:`ExprError` naming what is not allowed.
    """
    if isinstance(src, bool):
        raise ExprError(f"expected an expression string or a number, got boolean {src!r}")
    if isinstance(src, (int, float)):
        if isinstance(src, float) and not math.isfinite(src):
            raise ExprError(f"number {src!r} is not finite")
        src = repr(src) if isinstance(src, float) else str(src)
    if not isinstance(src, str):
        raise ExprError(f"expected an expression string or a number, got {type(src).__name__}")
    if len(src) > MAX_SOURCE:
        raise ExprError(f"expression is longer than {MAX_SOURCE} characters ({len(src)})")
    text = src.strip()
    if not text:
        raise ExprError("empty expression")
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as e:
        raise ExprError(f"syntax error: {e.msg}") from None
    except (ValueError, RecursionError, MemoryError) as e:
        raise ExprError(f"cannot parse expression: {type(e).__name__}") from None
    try:
        result = _Compiler().visit(tree)
    except RecursionError:
        raise ExprError("expression is nested too deeply") from None
    code = tuple((int(op), float(arg)) for op, arg in _emit(result))
    if len(code) > MAX_INSTRUCTIONS:
        raise ExprError(
            f"expression compiles to {len(code)} instructions (at most {MAX_INSTRUCTIONS})"
        )
    depth = stack_depth(code)
    if depth > MAX_STACK:
        raise ExprError(f"expression needs a stack depth of {depth} (at most {MAX_STACK})")
    return Expr(source=src, code=code)
