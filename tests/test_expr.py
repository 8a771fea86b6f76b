import doctest

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robotask.core import expr as expr_module
from robotask.core.attributes import THREE, TWO
from robotask.core.expr import (
    And,
    ExprError,
    Not,
    Or,
    Token,
    canonical,
    conjoin,
    parse,
    parse_valid,
    tokens_of,
    validate,
)


def exprs(voc):
    leaves = st.sampled_from(voc.tokens).map(Token)
    return st.recursive(
        leaves,
        lambda inner: st.one_of(
            inner.map(Not),
            st.lists(inner, min_size=2, max_size=3).map(lambda xs: And(tuple(xs))),
            st.lists(inner, min_size=2, max_size=3).map(lambda xs: Or(tuple(xs))),
        ),
        max_leaves=6,
    )


def test_doctests():
    assert doctest.testmod(expr_module).failed == 0


@settings(max_examples=200, deadline=None)
@given(exprs(TWO))
def test_format_parse_round_trip(e):
    assert canonical(parse(str(e)), TWO) == canonical(e, TWO)


@settings(max_examples=200, deadline=None)
@given(exprs(THREE))
def test_canonical_is_stable(e):
    c = canonical(e, THREE)
    assert canonical(c, THREE) == c
    assert str(canonical(parse(str(c)), THREE)) == str(c)


@settings(max_examples=300, deadline=None)
@given(exprs(THREE))
def test_factoring_out_shared_conjuncts_keeps_the_objects(e):
    from robotask.core.expr import factored
    from robotask.core.resolve import truth_table

    assert truth_table(factored(e), THREE, False) == truth_table(e, THREE, False)


def test_canonical_orders_colour_material_type():
    assert (
        str(parse_valid("pickup_ball AND pickup_metal AND pickup_red", THREE))
        == "pickup_red AND pickup_metal AND pickup_ball"
    )
    assert str(parse_valid("NOT NOT pickup_red", TWO)) == "pickup_red"
    assert (
        str(parse_valid("pickup_key AND (pickup_blue OR pickup_red)", TWO))
        == "pickup_key AND (pickup_red OR pickup_blue)"
    )


@pytest.mark.parametrize(
    "text,position",
    [
        ("pickup_ball AND", 15),
        ("AND pickup_ball", 0),
        ("pickup_ball pickup_red", 12),
        ("(pickup_ball", 12),
        ("", 0),
        ("pickup_ball AND )", 16),
    ],
)
def test_parse_errors_point_at_the_token(text, position):
    with pytest.raises(ExprError) as info:
        parse(text)
    assert info.value.position == position
    assert "^" in str(info.value)


def test_validation_names_unknown_tokens():
    with pytest.raises(ValueError, match="pickup_purple"):
        validate(parse("pickup_purple AND pickup_ball"), THREE)
    validate(parse("pickup_purple AND pickup_ball"), TWO)


def test_tokens_and_conjoin():
    e = conjoin(parse("pickup_ball"), parse("pickup_red AND NOT pickup_box"))
    assert tokens_of(e) == ["pickup_ball", "pickup_red", "pickup_box"]
    assert isinstance(e, And) and len(e.operands) == 3
