"""Tests for core.bt.script, the BehaviorTree.CPP v4 script language.

Expected values follow BT.CPP 4.10 (tests/script_parser_test.cpp and the script cases of
shared/reference/bt_cases.md), restated here against a dict-backed env.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from core.bt.script import (
    FLOAT_EPSILON,
    ScriptError,
    ScriptProgram,
    ScriptRuntimeError,
    parse_script,
)


class DictEnv:
    """The smallest env a script needs: a dict of keys (None = entry without value) and enums."""

    def __init__(self, values: dict | None = None, enums: dict | None = None) -> None:
        self.values = dict(values or {})
        self.enums = dict(enums or {})

    def get(self, key: str) -> object:
        return self.values[key]

    def set(self, key: str, value: object) -> None:
        self.values[key] = value

    def contains(self, key: str) -> bool:
        return key in self.values


def run(source: str, env: DictEnv | None = None) -> object:
    return parse_script(source).execute(env if env is not None else DictEnv())


def cond(source: str, env: DictEnv) -> bool:
    return parse_script(source).evaluate_bool(env)


def parse_error(source: str) -> ScriptError:
    with pytest.raises(ScriptError) as info:
        parse_script(source)
    assert not isinstance(info.value, ScriptRuntimeError)
    return info.value


def runtime_error(source: str, env: DictEnv | None = None) -> ScriptRuntimeError:
    program = parse_script(source)  # must parse
    with pytest.raises(ScriptRuntimeError) as info:
        program.execute(env if env is not None else DictEnv())
    return info.value


# --------------------------------------------------------------------------------------------
# Script cases of bt_cases.md
# --------------------------------------------------------------------------------------------


def test_b1_12_script_condition_counts_to_five():
    env = DictEnv()
    run("var:=0", env)
    check = parse_script("var+=1; var>=5")
    results = [check.evaluate_bool(env) for _ in range(5)]
    assert results == [False, False, False, False, True]
    assert env.values["var"] == 5 and type(env.values["var"]) is int


def test_b3_15_skip_if_test_equals_true():
    env = DictEnv()
    run("test:=true", env)
    assert cond("test == true", env) is True


def test_b3_16_pause_with_retry_scripts():
    env = DictEnv()
    run("paused:=true; done:=false", env)
    while_paused = parse_script("paused")
    assert while_paused.evaluate_bool(env) is True
    run("paused:=false", env)
    assert while_paused.evaluate_bool(env) is False
    run("done = true", env)  # _onHalted
    assert env.values["done"] == 1.0


def test_b5_2_skip_if_and_on_success():
    env = DictEnv()
    run("test:=false", env)
    assert cond("test", env) is False
    run("test = true", env)
    assert cond("test", env) is True


def test_b8_1_assign_to_port_entry_created_without_value():
    # A port remapped to {myParam} creates the entry, empty, so '=' may assign it.
    env = DictEnv({"myParam": None})
    assert run(" myParam = 'hello' ", env) == "hello"
    run(" myParam = 'world' ", env)
    assert env.values["myParam"] == "world"


def test_b8_7_script_remap_reassigns_with_create_operator():
    env = DictEnv()
    run("value:=0", env)
    run("value:=1", env)
    assert env.values["value"] == 1 and type(env.values["value"]) is int


def test_b8_20_literal_ports_keep_their_numeric_type():
    env = DictEnv({"int_val": 42, "dbl_val": 3.14, "str_val": "hello", "remapped_val": 100})
    assert cond("int_val+1==43", env)
    assert cond("dbl_val>3.0", env)
    assert cond("remapped_val+1==101", env)
    assert cond("str_val == 'hello'", env)


def test_b9_8_root_keys_are_passed_to_the_env():
    env = DictEnv()
    run(" @var3:=3 ", env)
    assert env.values == {"@var3": 3}
    assert run("@var3 + 1", env) == 4.0


def test_b10_1_precondition_order_scripts():
    env = DictEnv()
    run("A:=1", env)
    assert cond("A!=1", env) is False  # _failureIf
    assert cond("A==2", env) is False  # _successIf
    assert cond("A==1", env) is True  # _skipIf


def test_b10_3_skip_subtree_on_data():
    env = DictEnv()
    run(" data:=true ", env)
    assert cond("data", env) is True


def test_b10_6_preconditions_basic():
    env = DictEnv({"A": 1})
    assert [cond(s, env) for s in ("A==1", "A==2")] == [True, False]  # _successIf on TestA, TestB
    assert [cond(s, env) for s in ("A==1", "A!=1")] == [True, False]  # _failureIf on TestC, TestD


def test_b10_5_while_doit():
    env = DictEnv()
    run(" doit:=true ", env)
    assert cond("doit", env) is True
    run(" doit:=false ", env)
    assert cond("doit", env) is False


def test_b10_7_issue533_chain_of_skip_and_on_success():
    env = DictEnv({"A": 3})
    skip_a, skip_b, skip_c = (parse_script(f"A!={i}") for i in (1, 2, 3))
    ran = []
    for _ in range(3):
        if not skip_c.evaluate_bool(env):
            ran.append("C")
            run("A=2", env)
        elif not skip_b.evaluate_bool(env):
            ran.append("B")
            run("A=1", env)
        elif not skip_a.evaluate_bool(env):
            ran.append("A")
    assert ran == ["C", "B", "A"]


def test_b10_9_while_false_then_on_halted_assigns():
    env = DictEnv({"A": 1, "B": 0})
    assert cond("A==1", env)
    env.values["A"] = 0
    assert not cond("A==1", env)
    run("B=69", env)
    assert env.values["B"] == 69 and type(env.values["B"]) is int


def test_b10_10_skip_from_a_bool_blackboard_value():
    env = DictEnv({"skip": True})
    assert cond("skip", env) is True
    env.values["skip"] = False
    assert cond("skip", env) is False


def test_issue595_uint8_zero_compares_equal_to_zero():
    assert cond("find_enemy==0", DictEnv({"find_enemy": 0})) is True


def test_issue523_not_of_a_bool_output():
    assert cond("!isLowBattery", DictEnv({"isLowBattery": True})) is False
    assert cond("!isLowBattery", DictEnv({"isLowBattery": False})) is True


def test_issue832_compare_with_negative_number():
    env = DictEnv()
    assert run("A:=0; A!=-1", env) == 1.0
    assert run("A:=-1; A!=-1", env) == 0.0
    assert run("A:=0; A==-1", env) == 0.0
    assert run("A:=0; A>-1", env) == 1.0
    assert run("A:=0; A<-1", env) == 0.0


def test_subtree_param_compared_with_true():
    # _skipIf="param != true": param may hold a number or the literal string 'true'.
    assert cond("param != true", DictEnv({"param": 1.0})) is False
    assert cond("param != true", DictEnv({"param": "true"})) is False
    assert cond("param != true", DictEnv({"param": "false"})) is True


# --------------------------------------------------------------------------------------------
# Literals
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "source, expected, kind",
    [
        ("628", 628, int),
        ("0x100", 256, int),
        ("0X1f", 31, int),
        ("3.14", 3.14, float),
        ("3.14e2", 314.0, float),
        ("3.14e-2", 0.0314, float),
        ("3e2", 300.0, float),
        ("-628", -628.0, float),  # unary minus yields a double, as in BT.CPP
        ("true", 1.0, float),
        ("false", 0.0, float),
        ("'hello world '", "hello world ", str),
        ("'true'", "true", str),
        ("''", "", str),
    ],
)
def test_literals(source, expected, kind):
    value = run(source)
    assert value == expected and type(value) is kind


@pytest.mark.parametrize(
    "source, column, fragment",
    [
        ("0X100g", 1, "invalid hexadecimal literal '0X100g'"),
        ("0X100.", 1, "invalid hexadecimal"),
        ("0x", 1, "invalid hexadecimal"),
        ("x := 3foo", 6, "invalid number '3foo'"),
        ("65.", 1, "expected digits after '.'"),
        ("a + 65.43foo", 5, "invalid number '65.43foo'"),
        ("3e", 1, "exponent"),
        ("y:=3e+", 4, "exponent"),
        ("a := 'hello", 6, "unterminated string"),
        ("a # b", 3, "unexpected character '#'"),
        ('a == "x"', 6, "unexpected character '\"'"),
        ("a . b", 3, "unexpected character '.'"),
        ("@ := 1", 1, "key name after '@'"),
        ("x := 99999999999999999999", 6, "does not fit in 64 bits"),
    ],
)
def test_bad_literals_are_parse_errors_with_columns(source, column, fragment):
    err = parse_error(source)
    assert err.column == column
    assert fragment in err.message


def test_dotdot_right_after_an_integer_is_concatenation():
    assert run("A:='65'; B:='66'; A..B") == "6566"
    assert run("'x' .. 65..'y'") == "x65y"


# --------------------------------------------------------------------------------------------
# Precedence and associativity
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "source, expected",
    [
        ("5 - 2 + 1", 4.0),
        ("10 - 3 - 2", 5.0),
        ("12 / 3 / 2", 2.0),
        ("12 / 3 * 2", 8.0),
        ("2 + 3 * 4 - 1", 13.0),
        ("(2 + 3) * 4", 20.0),
        ("2 * (3 + 4)", 14.0),
        ("-2 * 3", -6.0),
        ("10 + -3", 7.0),
        ("-(3 + 2)", -5.0),
        ("6 | 3 & 5", 7.0),  # & binds tighter than |
        ("6 ^ 3 & 5", 7.0),
        ("1 + 2 == 3", 1.0),  # arithmetic tighter than comparison
        ("4 & 6 == 4", 1.0),  # bitwise tighter than comparison: (4 & 6) == 4
        ("false || true && true", 1.0),
        ("false && true || true", 1.0),
        ("true && (6 | 0) == 6", 1.0),
        ("!0 == 1", 1.0),  # prefix binds tightest: (!0) == 1
        ("!!true", 1.0),
        ("1 < 2 == 1", 0.0),  # chained, not nested: 1<2 and 2==1
    ],
)
def test_precedence(source, expected):
    assert run(source) == expected


def test_assignment_takes_a_whole_expression_and_is_right_associative():
    env = DictEnv({"b": 0})
    assert run("a := b = 1 + 2 * 3", env) == 7.0
    assert env.values == {"a": 7, "b": 7}  # b keeps its int type; a takes b's value
    assert type(env.values["b"]) is int


def test_ternary_nests_to_the_right_and_takes_expressions():
    assert run("true ? 1 : 2") == 1
    assert run("false ? 1 : 2") == 2
    assert run("true ? 2 + 3 : 10") == 5.0
    assert run("false ? 10 : 2 + 3") == 5.0
    assert run("3 > 2 ? 'yes' : 'no'") == "yes"
    env = DictEnv({"x": 2})
    assert run("x == 1 ? 'one' : x == 2 ? 'two' : 'many'", env) == "two"
    assert run("x > 1 || false ? 'big' : 'small'", env) == "big"


# --------------------------------------------------------------------------------------------
# Operators and type rules
# --------------------------------------------------------------------------------------------


def test_arithmetic_always_gives_doubles():
    env = DictEnv({"x": 3, "y": 5})
    for source, expected in [("x+y", 8.0), ("y-x", 2.0), ("y*2", 10.0), ("y/2", 2.5), ("-x", -3.0)]:
        value = run(source, env)
        assert value == expected and type(value) is float


def test_division_by_zero_is_ieee():
    assert run("1/0") == math.inf
    assert run("-1/0") == -math.inf
    assert math.isnan(run("0/0"))
    env = DictEnv({"f": 2.0, "i": 2})
    assert run("f /= 0", env) == math.inf
    err = runtime_error("i /= 0", env)  # an int entry cannot hold inf
    assert err.column == 3 and "not an integer" in err.message


def test_bitwise_operators_need_integers():
    env = DictEnv({"x": 3, "y": 5})
    assert run("y & x", env) == 1.0
    assert run("y | x", env) == 7.0
    assert run("y ^ x", env) == 6.0
    assert run("y ^ 5.0", env) == 0.0  # integral doubles are fine
    assert run("~0") == -1.0
    assert run("~5.5") == -6.0  # truncates, like static_cast<int64_t>
    err = runtime_error("y ^ 5.1", env)
    assert err.column == 3 and "not an integer" in err.message


def test_logic_operators_cast_ints_strictly_and_doubles_c_style():
    assert run("true && false") == 0.0
    assert run("true || false") == 1.0
    assert run("2.5 && 1") == 1.0  # any non-zero double is true
    env = DictEnv({"flag": True, "count": 2})
    assert run("flag && 1", env) == 1.0
    err = runtime_error("count && flag", env)
    assert err.column == 7 and "castable to bool" in err.message
    assert "Operation not permitted" in runtime_error("'a' || true").message


def test_logic_operators_evaluate_both_sides():
    # BT.CPP has no short-circuit: the right side runs and may fail.
    err = runtime_error("false && missing")
    assert err.message == "Variable not found: missing" and err.column == 10
    env = DictEnv({"n": 0})
    run("true || (n := 1)", env)
    assert env.values["n"] == 1


def test_string_operators():
    env = DictEnv({"A": "hello", "B": " ", "C": "world"})
    assert run("A+B+C", env) == "hello world"
    assert run("A .. ' ' .. C", env) == "hello world"
    assert run("'n=' .. 2", env) == "n=2"
    assert run("1.5 .. 'm'", env) == "1.500000m"  # std::to_string of a double
    err = runtime_error("A - C", env)
    assert err.column == 3 and err.message == "Operation not permitted: [str] - [str]"
    assert runtime_error("A + 1", env).message == "Operation not permitted: [str] + [int]"
    assert "needs a string operand" in runtime_error("1 .. 2").message
    assert runtime_error("-A", env).message == "Invalid operator [-] for a string"
    assert runtime_error("!A", env).column == 1


@pytest.mark.parametrize(
    "source, expected",
    [
        ("1 < 2 < 3", 1.0),
        ("3 > 2 > 1", 1.0),
        ("1 < 2 > 3", 0.0),
        ("5 == 5 == 5", 1.0),
        ("5 == 5 != 3", 1.0),
        ("1 <= 2 <= 3", 1.0),
        ("3 >= 2 >= 1", 1.0),
        ("1 > 2 > missing", 0.0),  # a chain stops at its first false link
        (" 'hello' == 'hello'", 1.0),
        (" 'hello' != 'world'", 1.0),
        (" 'hello' < 'world'", 1.0),
        (" 'hello' > 'world'", 0.0),
        (" 'abc' < 'abd' ", 1.0),
        (" 'ab' < 'abc' ", 1.0),
    ],
)
def test_comparisons(source, expected):
    assert run(source) == expected


def test_number_equality_uses_float_epsilon():
    assert run("0.1 + 0.2 == 0.3") == 1.0
    assert run("1 == 1.0000001") == 1.0  # |diff| = 1e-7 <= FLT_EPSILON
    assert run("1 == 1.000001") == 0.0
    assert run("1 != 1.000001") == 1.0
    assert FLOAT_EPSILON == pytest.approx(1.1920929e-07)


def test_nan_comparisons_follow_bt_cpp_negated_forms():
    # BT.CPP implements a < b as !(a >= b), so nan compares "less" and "greater" at once.
    env = DictEnv({"n": math.nan})
    assert run("n < 1", env) == 1.0
    assert run("n > 1", env) == 1.0
    assert run("n == n", env) == 0.0


def test_string_compared_with_number_is_read_as_number():
    env = DictEnv({"s": "3", "t": "5abc", "u": "true", "c": "RED"}, enums={"RED": 1})
    assert run("s == 3", env) == 1.0
    assert run("3 == s", env) == 1.0
    assert run("s < 4", env) == 1.0
    assert run("t == 5", env) == 1.0  # from_chars reads the leading number
    assert run("u == 1", env) == 1.0
    assert run("c == 1", env) == 1.0  # an enum name inside a string
    assert run(" par1:='3'; par2:=4; par1!=par2", env) == 1.0
    err = runtime_error("'abc' == 1")
    assert err.column == 7 and "'abc'" in err.message


def test_comparing_other_types_is_an_error():
    @dataclass
    class Pose:
        x: float

    env = DictEnv({"p": Pose(1.0), "q": Pose(1.0)})
    err = runtime_error("p == 1", env)
    assert err.column == 3
    assert err.message == "Can't mix different types in Comparison. Left operand [Pose] right operand [int]"
    assert "Can't mix" in runtime_error("p == q", env).message


def test_uninitialized_entries_are_errors_in_operators():
    env = DictEnv({"x": None})
    for source, op in [("x < 0", "<"), ("x == 0", "=="), ("x + 1", "+"), ("x += 1", "+=")]:
        err = runtime_error(source, env)
        assert err.message == f"The left operand of the operator [{op}] is not initialized"
        assert err.column == 3
    err = runtime_error("y := x", env)
    assert err.message == "The right operand of the operator [:=] is not initialized"
    assert "y" not in env.values


# --------------------------------------------------------------------------------------------
# Names, enums, undefined variables
# --------------------------------------------------------------------------------------------


def test_undefined_variable_has_message_and_column():
    err = runtime_error("a:=1;\nb + foo")
    assert err.message == "Variable not found: b" and err.column == 7
    assert str(err) == "column 7: Variable not found: b"
    # not Python: a dunder name is just an unknown key
    assert runtime_error("__import__").message == "Variable not found: __import__"


def test_enums_resolve_as_doubles_and_shadow_keys():
    env = DictEnv({"RED": "a key"}, enums={"RED": 1, "BLUE": 3, "GREEN": 5})
    run("A:=RED; B:=RED; C:=BLUE", env)
    assert env.values["A"] == 1.0 and type(env.values["A"]) is float
    assert run("A==B", env) == 1.0
    assert run("A!=C", env) == 1.0
    assert run("RED", env) == 1.0  # the enum wins over the key
    assert run("GREEN * 2", env) == 10.0


def test_enums_are_looked_up_at_run_time():
    program = parse_script("THE_ANSWER + 0")
    env = DictEnv()
    with pytest.raises(ScriptRuntimeError):
        program.execute(env)
    env.enums["THE_ANSWER"] = 42
    assert program.execute(env) == 42.0


def test_and_or_are_not_keywords():
    # BT.CPP has no 'and' / 'or': "a and b" is three statements, the middle one a key.
    assert runtime_error("a and b", DictEnv({"a": 1, "b": 2})).message == "Variable not found: and"


# --------------------------------------------------------------------------------------------
# Assignment semantics
# --------------------------------------------------------------------------------------------


def test_assign_existing_requires_the_key():
    env = DictEnv({"x": 1})
    err = runtime_error("new_var=69", env)
    assert err.column == 8
    assert err.message.startswith("The blackboard entry [new_var] doesn't exist, yet.")
    assert "[:=] instead of [=]" in err.message
    assert "new_var" not in env.values
    assert "[:=] instead of [+=]" in runtime_error("other += 1", env).message


def test_create_returns_the_value_and_keeps_literal_types():
    env = DictEnv()
    assert run("x:= 3; y:=5.5; s:='hi'; x", env) == 3
    assert env.values == {"x": 3, "y": 5.5, "s": "hi"}
    assert type(env.values["x"]) is int


def test_compound_assignments_keep_the_entry_type():
    env = DictEnv({"x": 3, "f": 1.5})
    assert run("x+=1", env) == 4 and type(env.values["x"]) is int
    assert run("x -= 1", env) == 3
    assert run("x*=2", env) == 6
    assert run("x/=2", env) == 3 and type(env.values["x"]) is int
    err = runtime_error("x/=2", env)  # 1.5 does not fit an int entry
    assert err.column == 2 and "with type [int]" in err.message
    assert env.values["x"] == 3
    assert run("f *= 3", env) == 4.5


def test_assignments_cannot_change_the_type_of_an_entry():
    env = DictEnv({"x": 3, "A": "hello", "flag": False})
    assert "can't convert" not in runtime_error("x='msg'", env).message  # a number parse error
    assert runtime_error("x=A", env).message == "cannot convert the string 'hello' to a number"
    err = runtime_error("A=1.0", env)
    assert err.message == (
        "Error assigning a value to entry [A] with type [str]. "
        "The right operand has type [float] and can't be converted to [str]."
    )
    assert runtime_error("A := 2", env).column == 3  # := on an existing key checks types too
    assert "not an integer" in runtime_error("x = 2.5", env).message
    assert "not 0 or 1" in runtime_error("flag = 2", env).message
    assert env.values == {"x": 3, "A": "hello", "flag": False}


def test_assignment_converts_numbers_and_numeric_strings():
    env = DictEnv({"x": 3, "f": 0.5, "flag": False}, enums={"BATT": 1})
    assert run("x = '7'", env) == 7 and type(env.values["x"]) is int
    assert run("x = 2.0", env) == 2 and type(env.values["x"]) is int
    assert run("f = 2", env) == 2.0 and type(env.values["f"]) is float
    assert run("flag = true", env) is True
    assert run("flag = 'false'", env) is False
    assert run("x = 'BATT'", env) == 1


def test_string_compound_assignment():
    env = DictEnv({"s": "ab", "n": 1})
    assert run("s += 'cd'", env) == "abcd"
    assert runtime_error("s -= 'cd'", env).message == "The operator [-=] is not supported for strings"
    assert "non-numeric entry [s]" in runtime_error("s += 1", env).message
    assert "Only a string entry" in runtime_error("n += 'x'", env).message


def test_object_entries_accept_only_their_own_type():
    @dataclass
    class Goal:
        x: float

    env = DictEnv({"g": Goal(1.0), "h": Goal(2.0), "n": 0})
    assert run("g = h", env) == Goal(2.0)
    err = runtime_error("g = 1", env)
    assert "with type [Goal]" in err.message and "[int]" in err.message
    assert "with type [int]" in runtime_error("n = g", env).message


def test_assigning_to_something_that_is_not_a_key_is_a_parse_error():
    for source, column in [("1 := 2", 3), ("a + b := 3", 7), ("'hello' = 'world'", 9), ("-x = 1", 4)]:
        err = parse_error(source)
        assert err.column == column and "must be a blackboard key" in err.message


# --------------------------------------------------------------------------------------------
# Statements, parse errors, truthiness
# --------------------------------------------------------------------------------------------


def test_statements_and_separators():
    env = DictEnv()
    run("a:=1;;; b:=2;;", env)
    assert env.values == {"a": 1, "b": 2}
    assert run("a:=10; b:=20; a+b", env) == 30.0
    assert run("A:=5;\nB:=6", env) == 6
    # like BT.CPP, ';' is optional between statements
    assert run("c:=1 d:=2", env) == 2 and env.values["c"] == 1


@pytest.mark.parametrize(
    "source, column, message",
    [
        ("", 1, "empty script: expected at least one statement"),
        ("  \t\n\r", 1, "empty script: expected at least one statement"),
        (";a:=1", 1, "expected an operand, got ';'"),
        ("(1 + 2", 7, "expected ')' to close '(' at column 1, got end of script"),
        ("x := (a * (b + 1) c", 19, "expected ')' to close '(' at column 6, got 'c'"),
        ("a ? 1", 6, "expected ':' in the ternary started at column 3, got end of script"),
        ("x := ", 6, "expected an operand, got end of script"),
        ("1 +* 2", 4, "expected an operand, got '*'"),
        ("a == )", 6, "expected an operand, got ')'"),
        ("a := 1 )", 8, "expected an operand, got ')'"),
    ],
)
def test_parse_errors_have_exact_columns(source, column, message):
    err = parse_error(source)
    assert (err.column, err.message) == (column, message)
    assert str(err) == f"column {column}: {message}"


def test_truthiness_of_conditions():
    env = DictEnv({"one": 1, "two": 2, "half": 0.5, "s": "true", "e": None, "b": True})
    assert cond("one", env) is True
    assert cond("half", env) is True
    assert cond("b", env) is True
    assert cond("two + 0", env) is True  # arithmetic gives a double
    assert cond("0.0", env) is False
    err = pytest.raises(ScriptRuntimeError, cond, "x:=1; two", env).value
    assert err.column == 7 and "other than 0 or 1" in err.message
    assert "type [str]" in pytest.raises(ScriptRuntimeError, cond, "s", env).value.message
    assert "not initialized" in pytest.raises(ScriptRuntimeError, cond, "e", env).value.message


def test_ternary_condition_is_read_as_a_number():
    env = DictEnv({"s": "5", "z": "0", "w": "yes"})
    assert run("s ? 1 : 2", env) == 1
    assert run("z ? 1 : 2", env) == 2
    err = runtime_error("w ? 1 : 2", env)
    assert err.column == 3 and "not a number" in err.message


def test_a_program_is_reusable_across_envs():
    program = parse_script("count := count + 1 ; count > 2")
    assert isinstance(program, ScriptProgram) and program.source.startswith("count")
    first, second = DictEnv({"count": 0}), DictEnv({"count": 5})
    assert [program.evaluate_bool(first) for _ in range(3)] == [False, False, True]
    assert program.evaluate_bool(second) is True
    assert first.values["count"] == 3 and second.values["count"] == 6


def test_runtime_errors_are_script_errors():
    err = runtime_error("missing + 1")
    assert isinstance(err, ScriptError) and err.column == 1


def test_condition_runs_fast_enough_for_every_tick():
    # A typical precondition should cost a few microseconds; the bound is loose for busy CI.
    import time

    program = parse_script("battery > 0.2 && state == READY")
    env = DictEnv({"battery": 0.5, "state": 2}, enums={"READY": 2})
    n = 20000
    start = time.perf_counter()
    for _ in range(n):
        program.evaluate_bool(env)
    per_call = (time.perf_counter() - start) / n
    assert per_call < 50e-6
