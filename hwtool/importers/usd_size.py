"""An upper bound of a USD stage's composed prim count, read from its layers' prim specs before
usd-core composes anything (CONTRACT.md, hostile input).

Composition multiplies: a 3 KB layer whose prims reference the level below twice per level
composes 2^24 prims, and usd-core then exhausts memory inside `Stage.Open` (the process is
killed, nothing said). Counting the specs is linear in the layers' size: a prim is itself,
its children, every variant's children (all of them: an upper bound) and what its
references, payloads, inherits and specializes bring, each target counted once and
remembered. An instanceable prim's arcs are composed once, as one prototype, so a target is
counted once however many instanceable prims use it. Cycles count once (usd-core reports
them). Layers that do not open count nothing: `Stage.Open` reports them.

Every layer path is looked at before anything opens it: one naming a pipe or a device (also
through a symlink) is refused, as the input itself is (`formats.input_format`): usd-core would
open and read it, and opening a pipe nobody writes waits for ever.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import FormatError, LimitError
from ..inputfile import is_pipe_or_device


def check_composed_size(path: Path, limits) -> list:
    """Raise HW-E-LIMIT-NODES when the stage of `path` could compose more than
    `limits.max_nodes` prims (HW-E-LIMIT-DEPTH past `limits.max_depth` levels of specs).

    Returns the layers it opened: held while `Stage.Open` runs, they are not parsed twice."""
    from pxr import Sdf

    # a root layer that does not open fails here with pxr's own error, as Stage.Open would (a
    # corrupt crate's error can take pxr 10 s to write: once, not again in Stage.Open)
    root = Sdf.Layer.FindOrOpen(str(path))
    if root is None:
        return []
    bound = _Bound(limits.max_depth)
    bound.opened.append(root)
    # plain Python recursion (no C call in between), a few frames per level of specs
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 4 * limits.max_depth + 500))
    try:
        total = bound.layer(root) + bound.shared
    except RecursionError:
        raise LimitError(f"USD: prims nested more than {limits.max_depth:,} deep",
                         code="HW-E-LIMIT-DEPTH") from None
    finally:
        sys.setrecursionlimit(old)
    max_prims = limits.max_nodes
    if total > max_prims:
        raise LimitError(f"USD: the layers compose up to {total:,} prims, more than the "
                         f"{max_prims:,} allowed", code="HW-E-LIMIT-NODES")
    return bound.opened


def _open(opener):
    try:
        return opener()
    except Exception:  # Tf.ErrorException of a bad layer: Stage.Open reports it
        return None


class _Bound:
    """Keys are (layer identifier, Sdf.Path): a path's text grows with its depth, so text keys of a
    20,000-deep chain of prims took 1.4 GB (MemoryError) before the depth limit was reached."""

    def __init__(self, max_depth: int) -> None:
        self.memo: dict[tuple, int] = {}
        self.busy: set = set()
        self.max_depth = max_depth
        self.depth = 0             # prim() calls open: prims nested, through arcs too
        self.shared = 0            # prototypes of instanceable prims, each counted once
        self.shared_keys: set = set()
        self.opened: list = []

    def layer(self, layer) -> int:
        key = ("layer", layer.identifier)
        if key in self.busy or key in self.memo:
            return 0
        self.busy.add(key)
        total = 0
        for spec in layer.rootPrims:
            if spec is not None:          # a corrupt crate can list a prim it cannot give
                total += self.prim(layer, spec.path)
        for sub in layer.subLayerPaths:
            sub_layer = self.asset(layer, sub)
            if sub_layer is not None:
                total += self.layer(sub_layer)
        self.busy.discard(key)
        self.memo[key] = total
        return total

    def asset(self, layer, asset_path: str):
        from pxr import Sdf

        resolved = Sdf.ComputeAssetPathRelativeToLayer(layer, asset_path)
        _refuse_special_file(resolved, asset_path, layer)
        opened = _open(lambda: Sdf.Layer.FindOrOpen(resolved))
        if opened is not None:
            self.opened.append(opened)
        return opened

    def prim(self, layer, path) -> int:
        key = (layer.identifier, path)
        if key in self.memo:
            return self.memo[key]
        if key in self.busy:
            return 0
        spec = layer.GetPrimAtPath(path)
        if spec is None:
            return 0
        if self.depth >= self.max_depth:
            text = str(path)   # a deep path is long: the start and the name say where
            raise LimitError(f"USD: prims nested more than {self.max_depth:,} deep", code="HW-E-LIMIT-DEPTH",
                             where=text if len(text) <= 120 else f"{text[:60]}.../{path.name}")
        self.busy.add(key)
        self.depth += 1
        count = self.spec(layer, spec)
        self.depth -= 1
        self.busy.discard(key)
        self.memo[key] = count
        return count

    def spec(self, layer, spec) -> int:
        """The prim itself, its children, its variants' children and what its arcs bring."""
        count = 1
        for child in spec.nameChildren:
            if child is not None:
                count += self.prim(layer, child.path)
        for vset in spec.variantSets.values():
            for variant in (vset.variants.values() if vset is not None else ()):
                if variant is not None and variant.primSpec is not None:
                    count += self.spec(layer, variant.primSpec) - 1
        instanceable = bool(spec.instanceable)
        for target_layer, target in self.arcs(layer, spec):
            # the target's prim merges into this one: its children (and arcs) come along
            target_count = self.prim(target_layer, target)
            if not instanceable:
                count += max(target_count - 1, 0)
            elif (target_layer.identifier, target) not in self.shared_keys:
                # one prototype per target: its root and everything below
                self.shared_keys.add((target_layer.identifier, target))
                self.shared += target_count
        return count

    def arcs(self, layer, spec):
        """(layer, prim path) of every reference, payload, inherit and specialize of `spec`."""
        from pxr import Sdf

        for items in (_items(spec.referenceList), _items(spec.payloadList)):
            for item in items:
                target_layer = self.asset(layer, item.assetPath) if item.assetPath else layer
                if target_layer is None:
                    continue
                target = item.primPath
                if target.isEmpty:
                    if not target_layer.defaultPrim:
                        continue
                    target = Sdf.Path("/" + target_layer.defaultPrim)
                yield target_layer, target
        for path in (*_items(spec.inheritPathList), *_items(spec.specializesList)):
            yield layer, path


def _refuse_special_file(resolved: str, asset_path: str, layer) -> None:
    """HW-E-USD-LAYER when a layer path names a pipe, a device or a socket (a missing file, a
    folder or a regular file is left to usd-core, which reports what it cannot open)."""
    if is_pipe_or_device(resolved.split("[", 1)[0]):   # "a.usdz[inner.usdc]" lives in a.usdz
        where = Path(layer.realPath.split("[", 1)[0]).name if layer.realPath else layer.identifier
        raise FormatError(f"USD layer '{asset_path}' is not a regular file (a pipe or a device)",
                          code="HW-E-USD-LAYER", where=where)


def _items(list_op) -> list:
    return [*list_op.explicitItems, *list_op.prependedItems, *list_op.appendedItems,
            *list_op.addedItems]
