"""Validation never raises, whatever a script assigned to a node after construction."""

from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st

import hwtool.model as M
from hwtool.model import fields_of
from hwtool.model.validate import validate

from .worlds import valid_world

JUNK = st.one_of(st.none(), st.integers(-2 ** 70, 2 ** 70), st.floats(allow_nan=True), st.text(max_size=5),
                 st.binary(max_size=5), st.just([1, "a"]), st.just((math.nan,) * 3), st.just(((0.5,),)),
                 st.just(M.Group()), st.just(object()), st.lists(st.just(M.Geom()), max_size=2))


def all_nodes(scene):
    stack, out = list(scene.roots), []
    while stack:
        n = stack.pop()
        out.append(n)
        stack.extend(getattr(n, "children", []))
    return out


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_validate_survives_junk_components(data):
    scene = valid_world()
    nodes = all_nodes(scene)
    for _ in range(data.draw(st.integers(1, 4))):
        node = data.draw(st.sampled_from(nodes))
        name, _ = data.draw(st.sampled_from(fields_of(node)))
        setattr(node, name, data.draw(JUNK))
    issues = validate(scene)
    assert isinstance(issues, list)
    assert all(i.code in __import__("hwtool.model.issues", fromlist=["ISSUES"]).ISSUES for i in issues)
