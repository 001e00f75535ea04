"""The Java node: a Java routine located in space, with node arguments (Table 10-1, spec 10.1-10.2)."""

from __future__ import annotations

import dataclasses

from .fields import CType, component
from .node import Located, Node


@dataclasses.dataclass(eq=False, repr=False)
class Java(Located):
    """An instance of a Java process (Table 10-1).

    hwtool's decisions for "Reference to Java routine": `routine` names the
    entry point (``door`` or ``pkg.Class.method``); the code is carried as
    `source` text and/or `bytecode` (a class file).  The spec's binary form
    holds byte code and its text form source text; hwtool keeps both
    components in both forms so neither is lost in a round trip, and
    validation warns when neither is present.  `arguments` are references to
    nodes of the same scene, passed in order as the routine's ``int obj``
    handles (spec 14.1).  The node's location scopes its execution
    (execution culling, spec 10.2), not its arguments'.
    """

    KIND = "Java"
    KIND_ID = 67

    routine: str = component(CType.STR, "", spec="Java routine (entry point)")
    source: str = component(CType.STR, "", spec="Java routine (source text)")
    bytecode: bytes = component(CType.BYTES, b"", spec="Java routine (byte code)")
    arguments: list[Node] = component(CType.REFS, factory=list, spec="First ... Last routine argument")
