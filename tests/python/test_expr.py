"""The force-expression compiler: whitelist, bytecode, folding, capacity, reference evaluator."""

import dataclasses
import math

import pytest

from ringleader.scenario.errors import ExprError
from ringleader.scenario.expr import (
    ABS,
    ADD,
    CONST,
    COS,
    DIV,
    EXP,
    LOG,
    MAX_INSTRUCTIONS,
    MAX_SOURCE,
    MAX_STACK,
    MUL,
    NEG,
    POW,
    SIN,
    SQRT,
    SUB,
    TAN,
    VAR,
    Expr,
    compile_expr,
)

STATE = dict(x=1.3, y=-0.7, vx=2.1, vy=0.4, t=3.5)
X, Y, VX, VY, T = STATE.values()


def ev(src, **kw):
    s = {**STATE, **kw}
    return compile_expr(src).evaluate(s["x"], s["y"], s["vx"], s["vy"], s["t"])


# --- every allowed construct evaluates like math ------------------------------------------

ALLOWED = [
    ("8", 8.0),
    ("2.5", 2.5),
    ("1e3", 1000.0),
    ("pi", math.pi),
    ("x", X),
    ("y", Y),
    ("vx", VX),
    ("vy", VY),
    ("t", T),
    ("x + y", X + Y),
    ("x - y", X - Y),
    ("x * y", X * Y),
    ("x / y", X / Y),
    ("x ** 2", X**2),
    ("x ** y", X**Y),
    ("2 ** 3 ** 2", 2.0**9),
    ("-x", -X),
    ("+x", X),
    ("- -x", X),
    ("sin(x)", math.sin(X)),
    ("cos(x)", math.cos(X)),
    ("tan(x)", math.tan(X)),
    ("exp(y)", math.exp(Y)),
    ("log(vx)", math.log(VX)),
    ("sqrt(vx)", math.sqrt(VX)),
    ("abs(y)", abs(Y)),
    ("8*sin(x/4)", 8 * math.sin(X / 4)),
    ("x - y - t", X - Y - T),
    ("x / y / t", X / Y / T),
    ("x - (y - t)", X - (Y - T)),
    ("(x + y) * (vx - vy) / t", (X + Y) * (VX - VY) / T),
    ("-x ** 2", -(X**2)),
    ("sqrt(x*x + y*y) * cos(2*pi*t/10)", math.hypot(X, Y) * math.cos(2 * math.pi * T / 10)),
    ("abs(sin(vx)) ** 0.5 + exp(-t)", abs(math.sin(VX)) ** 0.5 + math.exp(-T)),
    ("  x  ", X),
]


@pytest.mark.parametrize("src,expected", ALLOWED)
def test_allowed_construct_evaluates_like_math(src, expected):
    assert ev(src) == pytest.approx(expected, rel=1e-14, abs=1e-14)


def test_variables_map_to_their_numbers():
    for i, name in enumerate(["x", "y", "vx", "vy", "t"]):
        assert compile_expr(name).code == ((VAR, float(i)),)


def test_opcodes_match_the_design_table():
    assert (CONST, VAR, ADD, SUB, MUL, DIV, POW, NEG) == tuple(range(8))
    assert (SIN, COS, TAN, EXP, LOG, SQRT, ABS) == tuple(range(8, 15))


def test_bytecode_of_a_binary_expression_is_postfix():
    assert compile_expr("x - y").code == ((VAR, 0.0), (VAR, 1.0), (SUB, 0.0))
    assert compile_expr("8*sin(x/4)").code == (
        (CONST, 8.0), (VAR, 0.0), (CONST, 4.0), (DIV, 0.0), (SIN, 0.0), (MUL, 0.0))
    assert compile_expr("-vy").code == ((VAR, 3.0), (NEG, 0.0))


def test_code_is_a_tuple_of_int_float_pairs():
    e = compile_expr("3*x + sin(t)")
    assert isinstance(e.code, tuple) and len(e.code) == 6  # 3 x * t sin +
    for op, arg in e.code:
        assert type(op) is int and type(arg) is float


def test_expr_is_frozen_and_keeps_its_source():
    e = compile_expr("x + 1")
    assert e.source == "x + 1"
    with pytest.raises(dataclasses.FrozenInstanceError):
        e.source = "y"  # type: ignore[misc]
    assert e == compile_expr("x + 1")


@pytest.mark.parametrize("value,expected", [(8, 8.0), (-3, -3.0), (2.5, 2.5), (1e-5, 1e-5)])
def test_numbers_are_accepted_as_toml_numbers(value, expected):
    e = compile_expr(value)
    assert e.code == ((CONST, expected),)
    assert e.evaluate(0, 0, 0, 0, 0) == expected
    assert isinstance(e.source, str)


# --- every forbidden construct is rejected ------------------------------------------------

FORBIDDEN = [
    ("__import__('os')", "__import__"),
    ("x.real", "attribute"),
    ("().__class__", "attribute"),
    ("lambda: 1", "lambda"),
    ("x if y else t", "conditional"),
    ("x < y", "comparison"),
    ("x == y", "comparison"),
    ("x and y", "boolean"),
    ("not x", "not"),
    ('"s"', "constant"),
    ("b'x'", "constant"),
    ("True", "True"),
    ("None", "None"),
    ("1j", "1j"),
    ("foo(x)", "foo"),
    ("sin(x, y)", "one argument"),
    ("sin()", "one argument"),
    ("sin(x=1)", "keyword"),
    ("sin(*x)", "starred"),
    ("e", "'e'"),
    ("z", "'z'"),
    ("math.sin(x)", "attribute"),
    ("sin(x)(y)", "calling"),
    ("x[0]", "subscript"),
    ("(x, y)", "tuple"),
    ("[x]", "list"),
    ("{x}", "set"),
    ("{1: x}", "dict"),
    ("[i for i in x]", "comprehension"),
    ("(x := 1)", "assignment"),
    ("f'{x}'", "f-string"),
    ("x // y", "//"),
    ("x % y", "%"),
    ("x ^ 2", "^"),
    ("x & y", "&"),
    ("x | y", "|"),
    ("x << 1", "<<"),
    ("~x", "~"),
    ("x @ y", "@"),
    ("", "empty"),
    ("   ", "empty"),
    ("x +", "syntax"),
    ("x = 1", "syntax"),
    ("import os", "syntax"),
    ("x; y", "syntax"),
    ("inf", "'inf'"),
    ("nan", "'nan'"),
    ("1e999", "finite"),
    ("eval('1')", "eval"),
    ("pi()", "pi"),
]


@pytest.mark.parametrize("src,fragment", FORBIDDEN)
def test_forbidden_construct_is_rejected_with_a_message_naming_it(src, fragment):
    with pytest.raises(ExprError) as info:
        compile_expr(src)
    assert fragment in str(info.value)
    assert fragment in info.value.message


@pytest.mark.parametrize("value", [True, False, None, [1], {"a": 1}, float("nan"), float("inf")])
def test_non_string_non_number_input_is_rejected(value):
    with pytest.raises(ExprError):
        compile_expr(value)


def test_expr_error_is_a_value_error():
    assert issubclass(ExprError, ValueError)


# --- capacity ------------------------------------------------------------------------------


def test_64_instructions_accepted_65_rejected():
    # a sum of k variables is 2k - 1 instructions
    e = compile_expr("-(" + "+".join(["x"] * 32) + ")")  # 63 + NEG = 64
    assert len(e.code) == MAX_INSTRUCTIONS == 64
    assert e.evaluate(1, 0, 0, 0, 0) == -32.0
    with pytest.raises(ExprError, match="instructions"):
        compile_expr("+".join(["x"] * 33))  # 65


def test_stack_depth_16_accepted_17_rejected():
    def nested(k):  # x+(x+(x+...)): k variables, depth k
        return "(x+" * (k - 1) + "x" + ")" * (k - 1)

    e = compile_expr(nested(16))
    assert e.stack_depth == MAX_STACK == 16
    assert len(e.code) <= MAX_INSTRUCTIONS
    assert e.evaluate(1, 0, 0, 0, 0) == 16.0
    with pytest.raises(ExprError, match="stack depth of 17"):
        compile_expr(nested(17))


def test_left_nested_sum_needs_only_depth_two():
    assert compile_expr("+".join(["x"] * 32)).stack_depth == 2


def test_source_length_limit():
    ok = "x" + " " * (MAX_SOURCE - 1)
    assert len(ok) == 1000
    compile_expr(ok)
    with pytest.raises(ExprError, match="1000"):
        compile_expr(ok + " ")


def test_deep_nesting_is_an_expr_error_not_a_crash():
    for src in ["-" * 999 + "x", "(" * 400 + "x" + ")" * 400, "sin(" * 200 + "x" + ")" * 200]:
        with pytest.raises(ExprError):
            compile_expr(src)


# --- constant folding ----------------------------------------------------------------------


@pytest.mark.parametrize("src,value", [
    ("2*3+1", 7.0),
    ("-2", -2.0),
    ("pi", math.pi),
    ("2*pi", 2 * math.pi),
    ("sin(pi/2)", 1.0),
    ("sqrt(16) ** 0.5", 2.0),
    ("2 ** -1", 0.5),
    ("exp(0) + log(1) + abs(-3)", 4.0),
    ("+-+4", -4.0),
])
def test_pure_constant_expression_folds_to_one_const(src, value):
    e = compile_expr(src)
    assert len(e.code) == 1 and e.code[0][0] == CONST
    assert e.code[0][1] == pytest.approx(value, rel=1e-15)
    assert e.is_constant


def test_constant_subtrees_fold_inside_variable_expressions():
    assert compile_expr("x * (2 + 3)").code == ((VAR, 0.0), (CONST, 5.0), (MUL, 0.0))
    assert compile_expr("8*sin(pi/6)*y").code == (
        (CONST, 8 * math.sin(math.pi / 6)), (VAR, 1.0), (MUL, 0.0))
    # no algebraic rewriting of non-constant subtrees
    assert compile_expr("x * 1").code == ((VAR, 0.0), (CONST, 1.0), (MUL, 0.0))


def test_non_finite_constant_is_not_folded_and_evaluates_to_zero():
    e = compile_expr("1/0")
    assert len(e.code) == 3
    assert e.evaluate(0, 0, 0, 0, 0) == 0.0
    assert e.evaluate_raw(0, 0, 0, 0, 0) == math.inf
    assert math.isinf(compile_expr("exp(1000)").evaluate_raw(0, 0, 0, 0, 0))


# --- non-finite results: 0.0 via evaluate, IEEE via evaluate_raw -------------------------


@pytest.mark.parametrize("src,raw", [
    ("x/0", math.inf),
    ("-x/0", -math.inf),
    ("x/y", math.inf),        # y = 0
    ("y/y", math.nan),        # 0/0
    ("log(y)", -math.inf),
    ("log(-x)", math.nan),
    ("sqrt(-x)", math.nan),
    ("exp(1000*x)", math.inf),
    ("(-x) ** 0.5", math.nan),
    ("y ** -1", math.inf),
    ("10 ** (1000*x)", math.inf),
    ("sin(exp(1000*x))", math.nan),
])
def test_non_finite_result_evaluates_to_zero(src, raw):
    e = compile_expr(src)
    got = e.evaluate_raw(1.0, 0.0, 0.0, 0.0, 0.0)
    if math.isnan(raw):
        assert math.isnan(got)
    else:
        assert got == raw
    assert e.evaluate(1.0, 0.0, 0.0, 0.0, 0.0) == 0.0


def test_finite_result_after_infinite_intermediate_is_kept():
    # only the final value is checked, as in the core
    assert compile_expr("1/(x/0)").evaluate(1.0, 0, 0, 0, 0) == 0.0
    assert compile_expr("exp(-1/y)").evaluate_raw(0, 0.0, 0, 0, 0) == 0.0  # exp(-inf)


def test_evaluate_is_deterministic_and_uses_the_given_state():
    e = compile_expr("8*sin(x/4)")
    assert e.evaluate(4 * math.pi / 2, 0, 0, 0, 0) == pytest.approx(8.0)
    assert e.evaluate(0, 100, 100, 100, 100) == 0.0


def test_hand_built_expr_evaluates():
    e = Expr(source="x+t", code=((VAR, 0.0), (VAR, 4.0), (ADD, 0.0)))
    assert e.evaluate(1, 2, 3, 4, 5) == 6.0
