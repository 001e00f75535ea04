"""Check a scene against every rule the spec states (spec 3-10); codes in `issues.ISSUES`.

``validate(scene) -> list[Issue]``: each issue has a stable code, the code's
severity, a message and where it is (``node /Root/Arm[2]``).  The walk is
iterative (`walk.Tree`), so cycles and 100,000-deep chains are reported, not
crashed on.  Validation never raises on a bad scene and never changes it.
"""

from __future__ import annotations

import math
from typing import Iterable

from ..diagnostics import Issue
from ..errors import HwError, at_node
from . import rules
from .coerce import _plan
from .fields import CType, fields_of
from .flags import Flags
from .groups import GROUP_KINDS, HRoot, Instance, Prototype
from .issues import ISSUES
from .node import Node, children_of
from .operators import ATTRIBUTE_OPERATORS, ElementalOperator, TRANSFORM_OPERATORS
from .shapes import Collision, Geom
from .walk import Tree

ALWAYS_VALID = (Flags.CONSTANT_TRANSFORM | Flags.STATIC_TRANSFORM | Flags.DYNAMIC_TRANSFORM
                | Flags.WRITE_DISABLED | Flags.READ_DISABLED)
GROUP_FLAGS = (Flags.UNION_CONST | Flags.CULL_SEP | Flags.DB_ORG | Flags.ELE_ANI_PRESENT
               | Flags.ELE_ANI_XFORM | Flags.ELE_ANI_ATTR)
ELE_ANI = Flags.ELE_ANI_PRESENT | Flags.ELE_ANI_XFORM | Flags.ELE_ANI_ATTR
TRANSFORM_FLAGS = (Flags.CONSTANT_TRANSFORM, Flags.STATIC_TRANSFORM, Flags.DYNAMIC_TRANSFORM)
KNOWN_BITS = sum(int(f) for f in Flags)  # every single-bit member, once


def valid_flags(kind: type) -> Flags:
    """The annotations that apply to `kind` (spec 6.2-6.4, 6.4.3, 7.2)."""
    allowed = ALWAYS_VALID
    if issubclass(kind, GROUP_KINDS):
        allowed |= GROUP_FLAGS
    if issubclass(kind, Instance):
        allowed |= Flags.INSTANCE
    if issubclass(kind, (Geom, Collision)):
        allowed |= Flags.GEOM_WRITE_DISABLED | Flags.GEOM_READ_DISABLED
    if issubclass(kind, ElementalOperator):
        allowed |= Flags.SPLINE_WRITE_DISABLED | Flags.SPLINE_READ_DISABLED
    return allowed


class Checker:
    """Collects issues for one scene; the rule functions in `rules` report through it."""

    def __init__(self, tree: Tree):
        self.tree = tree
        self.issues: list[Issue] = []
        self.broken: set[int] = set()  # nodes whose components are not in stored form: rules skip them

    def report(self, code: str, message: str, node: Node | None = None) -> None:
        severity = ISSUES[code][0]
        where = at_node(self.tree.path(node)) if node is not None and node in self.tree else None
        self.issues.append(Issue(code, severity, message, where))


def validate(scene, *, max_depth: int | None = None) -> list[Issue]:
    """All issues of `scene`: scene-wide ones first, then node by node in tree order, then
    references and prototypes (errors, warnings and infos mixed).

    `max_depth` (default: `hwtool.options.Limits().max_depth`) only adds a
    warning; deeper trees are still checked.
    """
    if max_depth is None:
        from ..options import Limits
        max_depth = Limits().max_depth
    roots = list(getattr(scene, "roots", scene))
    tree = Tree(roots)
    check = Checker(tree)
    if not roots:
        check.report("HW-W-EMPTY-SCENE", "the scene has no HRoot")
    for node, parent, index in tree.cycles:
        check.report("HW-E-NODE-CYCLE", f"{_name(node)} is a child of its own descendant {_name(parent)}", parent)
    for node, parent, index in tree.repeats:
        check.report("HW-E-NODE-SHARED", f"{_name(node)} is also child {index} of {_name(parent)}", node)
    deepest = max(tree.depth.values(), default=0)
    if deepest > max_depth:
        check.report("HW-W-DEPTH", f"the tree is {deepest} levels deep (limit {max_depth})")
    for root in roots:
        if isinstance(root, Node) and not isinstance(root, HRoot):
            check.report("HW-E-ROOT-KIND", f"a {root.KIND} cannot be at the top; put it under an HRoot", root)
    for node in tree.nodes:
        if not isinstance(node, Node):
            parent = tree.parent.get(id(node))
            check.report("HW-E-NOT-A-NODE", f"{type(node).__name__} object among the children", parent)
            continue
        parent = tree.parent.get(id(node))
        if isinstance(node, HRoot) and parent is not None:
            check.report("HW-E-HROOT-PARENT", f"an HRoot is a child of {_name(parent)}", node)
        if not type(node).KIND:
            check.report("HW-I-UNKNOWN-KIND", f"record kind {getattr(node, 'kind_id', '?')} is not known to "
                         "this hwtool; kept unchanged, not checked", node)
            continue
        if not _components_ok(check, node):
            check.broken.add(id(node))
            continue
        _check_flags(check, node)
        if isinstance(node, GROUP_KINDS):
            _check_first_child(check, node)
        rules.check_node(check, node, parent)
    _check_references(check, tree)
    rules.check_prototypes(check, tree)
    return check.issues


def _name(node) -> str:
    if not isinstance(node, Node):
        return type(node).__name__
    return f"{node.KIND} {node.name!r}" if node.name else node.KIND


def _components_ok(check: Checker, node: Node) -> bool:
    """Every component has its stored type (or converts to it) and every float is finite."""
    ok = True
    for name, where, convert, stored in _checks(type(node)):
        value = getattr(node, name, None)
        if stored(value):
            continue
        try:
            new = convert(value, where)
        except HwError as exc:
            check.report("HW-E-COMPONENT", f"{where}: {exc.message}", node)
            ok = False
            continue
        if not _same_shape(value, new):
            check.report("HW-E-COMPONENT", f"{where} holds a {type(value).__name__}, not its stored form "
                         f"{type(new).__name__} (node.coerce() converts it)", node)
            ok = False
    if ok:
        numeric = _NUMERIC.get(type(node))
        if numeric is None:
            numeric = _NUMERIC[type(node)] = tuple((n, c.ctype) for n, c in fields_of(node)
                                                   if c.ctype in _FLOAT_TYPES)
        for name, ctype in numeric:
            bad = _first_nonfinite(ctype, getattr(node, name))
            if bad is not None:
                check.report("HW-E-NONFINITE", f"{node.KIND}.{name} holds {bad!r}", node)
    return ok


def _same_shape(value, stored) -> bool:
    """Whether rules can read `value` as they read its stored form: numbers for numbers
    (int for float), a list for a tuple, an int for flags."""
    if type(value) is type(stored):
        return True
    if isinstance(stored, float) or isinstance(stored, Flags):
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, (list, tuple)) and isinstance(stored, (list, tuple))


_CHECKS: dict[type, tuple] = {}


def _checks(kind: type) -> tuple:
    """Per kind: (name, where, converter, cheap test that the value already has its stored form)."""
    plan = _CHECKS.get(kind)
    if plan is None:
        comps = dict(fields_of(kind))
        plan = _CHECKS[kind] = tuple((name, where, convert, _stored_test(comps[name]))
                                     for name, where, convert in _plan(kind))
    return plan


def _stored_test(comp):
    from .geometry import CompressedGeometry
    from .transform import GenOri
    from .ucoord import UniverseCoord
    t = comp.ctype
    exact = {CType.F32: float, CType.F64: float, CType.STR: str, CType.BYTES: bytes, CType.BOOL: bool,
             CType.FLAGS: Flags, CType.GEN_ORI: GenOri, CType.UCOORD: UniverseCoord, CType.ENUM: comp.enum,
             CType.CHILDREN: list, CType.REFS: list}
    if t in exact:
        cls = exact[t]
        return lambda v: type(v) is cls
    if t in (CType.U8, CType.U16, CType.U32, CType.I32):
        return lambda v: False  # cheap enough to convert: range check
    if t is CType.GEOMETRY:
        return lambda v: isinstance(v, CompressedGeometry)
    if t is CType.REF:
        return lambda v: v is None or isinstance(v, Node)
    if t in (CType.VEC3D, CType.VEC3F, CType.COLOR3F, CType.QUAT4F):
        n = 4 if t is CType.QUAT4F else 3
        return lambda v: type(v) is tuple and len(v) == n and all(type(x) is float for x in v)
    return lambda v: False  # arrays: convert (checks every row)


_FLOAT_TYPES = frozenset({CType.F32, CType.F64, CType.VEC3D, CType.VEC3F, CType.COLOR3F, CType.QUAT4F,
                          CType.F64_LIST, CType.RECORDS, CType.GEN_ORI})
_NUMERIC: dict[type, tuple] = {}


def _first_nonfinite(ctype: CType, value):
    if ctype in (CType.F32, CType.F64):
        numbers: Iterable = (value,)
    elif ctype in (CType.VEC3D, CType.VEC3F, CType.COLOR3F, CType.QUAT4F, CType.F64_LIST):
        numbers = value
    elif ctype is CType.RECORDS:
        numbers = (x for row in value for x in row)
    elif ctype is CType.GEN_ORI:
        numbers = (*value.translation, *value.rotation, value.scale)
        if math.isfinite(sum(numbers)):
            return None
    else:
        return None
    numbers = tuple(numbers)
    if math.isfinite(sum(numbers)) if len(numbers) > 1 else all(map(math.isfinite, numbers)):
        return None
    for x in numbers:
        if not math.isfinite(x):
            return x
    return None


_VALID_BY_KIND: dict[type, int] = {}
_TRANSFORM_BITS = tuple(int(f) for f in TRANSFORM_FLAGS)


def _check_flags(check: Checker, node: Node) -> None:
    flags = int(node.flags)
    kind = type(node)
    valid = _VALID_BY_KIND.get(kind)
    if valid is None:
        valid = _VALID_BY_KIND[kind] = int(valid_flags(kind))
    if not flags & ~valid and not flags & _DB_ORG and not isinstance(node, Instance):
        if flags & _TRANSFORM_MASK in _TRANSFORM_BITS or not flags & _TRANSFORM_MASK:
            if not (flags & _XFORM and flags & _ATTR):
                return  # the common case: nothing to say
    unknown = flags & ~KNOWN_BITS
    if unknown:
        check.report("HW-E-FLAG-UNKNOWN", f"flags 0x{flags:08x} has unknown bits 0x{unknown:08x}", node)
    misplaced = flags & KNOWN_BITS & ~valid
    if misplaced:
        names = "|".join(f.name for f in Flags if f and f & misplaced)
        check.report("HW-E-FLAG-KIND", f"{names} does not apply to a {node.KIND}", node)
    if sum(1 for f in _TRANSFORM_BITS if flags & f) > 1:
        check.report("HW-E-FLAG-TRANSFORM-CONFLICT",
                     "at most one of CONSTANT_TRANSFORM, STATIC_TRANSFORM, DYNAMIC_TRANSFORM", node)
    if flags & _XFORM and flags & _ATTR:
        check.report("HW-E-FLAG-ANI-CONFLICT", "ELE_ANI_XFORM and ELE_ANI_ATTR together", node)
    if isinstance(node, Instance) and not flags & Flags.INSTANCE:
        check.report("HW-W-INSTANCE-FLAG", "an Instance should carry the INSTANCE annotation", node)
    if flags & _DB_ORG and not flags & Flags.CULL_SEP:
        check.report("HW-I-DB-ORG-CULL-SEP", "DB_ORG is almost always used with CULL_SEP", node)


_TRANSFORM_MASK = int(Flags.CONSTANT_TRANSFORM | Flags.STATIC_TRANSFORM | Flags.DYNAMIC_TRANSFORM)
_XFORM, _ATTR, _DB_ORG = int(Flags.ELE_ANI_XFORM), int(Flags.ELE_ANI_ATTR), int(Flags.DB_ORG)
_ELE_ANI_BITS = int(ELE_ANI)
_PRESENT = int(Flags.ELE_ANI_PRESENT)


def _check_first_child(check: Checker, group: Node) -> None:
    """ELE_ANI_* must agree with the first child (spec 3.1, 6.4)."""
    flags = int(group.flags)
    kids = children_of(group)
    first = kids[0] if kids else None
    is_op = isinstance(first, ElementalOperator)
    if not is_op and not flags & _ELE_ANI_BITS:
        return
    if is_op and not flags & _PRESENT:
        check.report("HW-E-ELE-ANI-MISSING", f"first child is a {first.KIND}; set ELE_ANI_PRESENT", group)
    if not is_op:
        check.report("HW-E-ELE-ANI-SPURIOUS",
                     f"ELE_ANI_* set but the first child is {_name(first) if first is not None else 'missing'}",
                     group)
        return
    xform = isinstance(first, TRANSFORM_OPERATORS)
    attr = isinstance(first, ATTRIBUTE_OPERATORS)
    if xform != bool(flags & _XFORM):
        check.report("HW-E-ELE-ANI-XFORM", f"ELE_ANI_XFORM is {'missing' if xform else 'set'} for a first "
                     f"child {first.KIND}", group)
    if attr != bool(flags & _ATTR):
        check.report("HW-E-ELE-ANI-ATTR", f"ELE_ANI_ATTR is {'missing' if attr else 'set'} for a first "
                     f"child {first.KIND}", group)
    if xform and flags & Flags.CONSTANT_TRANSFORM:
        check.report("HW-E-CONSTANT-TRANSFORM-ANIMATED",
                     f"CONSTANT_TRANSFORM, but the first child {first.KIND} animates the transform", group)
    if xform and isinstance(group, HRoot):
        check.report("HW-W-OPERATOR-HROOT", f"a {first.KIND} cannot animate an HRoot", group)


def _check_references(check: Checker, tree: Tree) -> None:
    """REF / REFS components point at nodes of this scene, outside READ_DISABLED subtrees (6.3)."""
    read_disabled: dict[int, bool] = {}

    def hidden(node: Node) -> bool:
        chain = []
        current = node
        verdict = False
        while current is not None:
            key = id(current)
            if key in read_disabled:
                verdict = read_disabled[key]
                break
            chain.append(key)
            if isinstance(current, Node) and rules.flag_bits(current) & Flags.READ_DISABLED:
                verdict = True
                break
            current = tree.parent.get(key)
        for key in chain:
            read_disabled[key] = verdict
        return verdict

    ref_fields: dict[type, tuple] = {}
    for node in tree.nodes:
        if not isinstance(node, Node) or id(node) in check.broken:
            continue
        kind = type(node)
        fields = ref_fields.get(kind)
        if fields is None:
            fields = ref_fields[kind] = tuple((n, c.ctype) for n, c in fields_of(kind)
                                              if c.ctype in (CType.REF, CType.REFS))
        for name, ctype in fields:
            if ctype is CType.REF:
                targets = [] if getattr(node, name) is None else [getattr(node, name)]
            else:
                targets = getattr(node, name)
                if not isinstance(targets, (list, tuple)):
                    continue  # reported as HW-E-COMPONENT
            for target in targets:
                if not isinstance(target, Node):
                    check.report("HW-E-NOT-A-NODE", f"{node.KIND}.{name} holds a {type(target).__name__}", node)
                elif target not in tree:
                    check.report("HW-E-REF-UNRESOLVED",
                                 f"{node.KIND}.{name} refers to {_name(target)}, which is not in the scene", node)
                elif hidden(target) and not _is_exempt(node, target, tree):
                    check.report("HW-E-REF-READ-DISABLED",
                                 f"{node.KIND}.{name} refers to {tree.path(target)}, which is READ_DISABLED",
                                 node)


def _is_exempt(node: Node, target: Node, tree: Tree) -> bool:
    """A Prototype's own parameters may lie in its READ_DISABLED subtree (nothing at run time sees them)."""
    return isinstance(node, Prototype) and any(a is node for a in tree.ancestors(target))
