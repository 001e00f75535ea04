"""glTF accessors to numpy arrays: buffer views, strides, sparse substitution, normalization.

Every declared offset, count and stride is checked against the bytes that
exist before a view is made (a hostile file cannot make us read past a
buffer or allocate more than it holds), and each failure is a `FormatError`
pointing at the accessor (``/accessors/N``).  Normalized integer attributes
(KHR_mesh_quantization, COLOR_0 as u8/u16, ...) are mapped to floats by the
glTF 2.0 rules (section 3.11): ``max(c / (2^(b-1) - 1), -1)`` for signed,
``c / (2^b - 1)`` for unsigned.
"""

from __future__ import annotations

import numpy as np

from ..errors import FormatError, LimitError

COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16,
             5125: np.uint32, 5126: np.float32}
WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


def ref(items, index, kind: str, where: str):
    """items[index] when `index` is a valid reference, else a FormatError naming `where`."""
    if isinstance(index, bool) or not isinstance(index, int) or items is None \
            or not 0 <= index < len(items):
        raise FormatError(f"{kind} reference {index!r} does not exist", code="HW-E-GLTF-REFERENCE",
                          where=where)
    return items[index]


def read_accessor(asset, index, *, normalize: bool = True, where: str = "") -> np.ndarray:
    """Accessor `index` as a (count, width) array (float64 when normalized/float, else int64)."""
    raw_accessors = asset.raw.get("accessors") or []
    acc = ref(raw_accessors, index, "accessor", where or f"/accessors/{index}")
    here = f"/accessors/{index}"
    ctype, kind, count = acc.get("componentType"), acc.get("type"), acc.get("count")
    if ctype not in COMPONENT or kind not in WIDTH:
        raise FormatError(f"unknown componentType {ctype!r} or type {kind!r}", code="HW-E-GLTF-ACCESSOR",
                          where=here)
    if not isinstance(count, int) or count < 0:
        raise FormatError(f"accessor count {count!r} is invalid", code="HW-E-GLTF-ACCESSOR", where=here)
    if count > asset.max_elements:
        raise LimitError(f"accessor of {count} elements exceeds the limit of {asset.max_elements}",
                         code="HW-E-LIMIT-VERTICES", where=here)
    dtype = np.dtype(COMPONENT[ctype]).newbyteorder("<")
    width = WIDTH[kind]
    if kind in ("MAT2", "MAT3") and dtype.itemsize < 4:
        raise FormatError(f"{kind} accessors of {dtype.itemsize}-byte components are not supported",
                          code="HW-E-GLTF-ACCESSOR", where=here)
    if acc.get("bufferView") is not None:
        out = _view(asset, acc["bufferView"], acc.get("byteOffset", 0), count, dtype, width, here)
    else:
        _check_unbacked(asset, count, here)
        out = np.zeros((count, width), dtype=dtype)
    if acc.get("sparse") is not None:
        out = _sparse(asset, acc["sparse"], out, dtype, width, here)
    if dtype.kind == "f":
        with np.errstate(invalid="ignore"):  # a signaling NaN warns on the cast; rejected below
            result = out.astype(np.float64)
        if not np.all(np.isfinite(result)):
            raise FormatError("accessor holds NaN or infinite values", code="HW-E-GLTF-ACCESSOR-VALUE",
                              where=here)
        return result
    if acc.get("normalized") and normalize:
        return normalized_to_float(out)
    return out.astype(np.int64)


UNBACKED_FLOOR = 1 << 16   # elements an accessor without a bufferView may always declare


def _check_unbacked(asset, count: int, where: str) -> None:
    """An accessor without a bufferView is zeros (plus its sparse values, glTF 2.0 section 3.6.2.3)
    that no byte of the file backs: a 300-byte file declaring 50,000,000 zero positions took
    2.7 GB.  Such accessors (morph targets over a real mesh, in practice) may declare at most one
    element per byte of the asset's buffers, or UNBACKED_FLOOR."""
    backed = sum(len(b) for b in asset.buffers)
    if count > max(UNBACKED_FLOOR, backed):
        raise FormatError(f"accessor of {count} elements without a bufferView (zeros) exceeds what the "
                          f"asset's {backed} buffer bytes can back (one element a byte, at least "
                          f"{UNBACKED_FLOOR})", code="HW-E-GLTF-ACCESSOR-LENGTH", where=where)


def normalized_to_float(values: np.ndarray) -> np.ndarray:
    """glTF 2.0 section 3.11 normalized integer -> float conversion."""
    info = np.iinfo(values.dtype)
    v = values.astype(np.float64)
    if info.min < 0:
        return np.maximum(v / info.max, -1.0)
    return v / info.max


def _view(asset, view_index, byte_offset, count, dtype, width, where) -> np.ndarray:
    views = asset.raw.get("bufferViews") or []
    view = ref(views, view_index, "bufferView", where + "/bufferView")
    vwhere = f"/bufferViews/{view_index}"
    buffer = ref(asset.buffers, view.get("buffer"), "buffer", vwhere + "/buffer")
    v_off, v_len = view.get("byteOffset", 0), view.get("byteLength")
    stride = view.get("byteStride") or dtype.itemsize * width
    if not all(isinstance(x, int) and x >= 0 for x in (v_off, v_len, stride, byte_offset)):
        raise FormatError("bufferView offsets/lengths are invalid", code="HW-E-GLTF-BUFFERVIEW", where=vwhere)
    if v_off + v_len > len(buffer):
        raise FormatError(f"bufferView ends at byte {v_off + v_len}, its buffer has {len(buffer)}",
                          code="HW-E-GLTF-BUFFERVIEW", where=vwhere)
    elem = dtype.itemsize * width
    if stride < elem:
        raise FormatError(f"byteStride {stride} is smaller than an element ({elem})",
                          code="HW-E-GLTF-BUFFERVIEW", where=vwhere)
    if count == 0:
        return np.zeros((0, width), dtype=dtype)
    needed = byte_offset + stride * (count - 1) + elem
    if needed > v_len:
        raise FormatError(f"accessor needs {needed} bytes of its bufferView, which has {v_len}",
                          code="HW-E-GLTF-ACCESSOR-LENGTH", where=where)
    if (v_off + byte_offset) % dtype.itemsize or stride % dtype.itemsize:
        # unaligned data: copy the bytes first so numpy can view them
        start = v_off + byte_offset
        raw = np.frombuffer(buffer, dtype=np.uint8, count=needed - byte_offset, offset=start)
        rows = np.lib.stride_tricks.as_strided(raw, shape=(count, elem), strides=(stride, 1))
        return np.ascontiguousarray(rows).view(dtype).reshape(count, width)
    base = np.frombuffer(buffer, dtype=dtype, count=(needed - byte_offset) // dtype.itemsize,
                         offset=v_off + byte_offset)
    if stride == elem:
        return base[:count * width].reshape(count, width)
    return np.lib.stride_tricks.as_strided(base, shape=(count, width),
                                           strides=(stride, dtype.itemsize)).copy()


def _sparse(asset, sparse, out, dtype, width, where) -> np.ndarray:
    if not isinstance(sparse, dict):
        raise FormatError("sparse is not an object", code="HW-E-GLTF-SCHEMA", where=where + "/sparse")
    n = sparse.get("count")
    idx, vals = sparse.get("indices") or {}, sparse.get("values") or {}
    if not isinstance(n, int) or n < 1 or not isinstance(idx, dict) or not isinstance(vals, dict):
        raise FormatError("sparse accessor is incomplete", code="HW-E-GLTF-ACCESSOR", where=where + "/sparse")
    itype = COMPONENT.get(idx.get("componentType"))
    if itype not in (np.uint8, np.uint16, np.uint32):
        raise FormatError("sparse indices must be unsigned integers", code="HW-E-GLTF-ACCESSOR",
                          where=where + "/sparse/indices")
    indices = _view(asset, idx.get("bufferView"), idx.get("byteOffset", 0), n,
                    np.dtype(itype).newbyteorder("<"), 1, where + "/sparse/indices")[:, 0].astype(np.int64)
    values = _view(asset, vals.get("bufferView"), vals.get("byteOffset", 0), n, dtype, width,
                   where + "/sparse/values")
    if len(indices) and (indices.max() >= len(out)):
        raise FormatError(f"sparse index {int(indices.max())} is past the accessor's {len(out)} elements",
                          code="HW-E-GLTF-ACCESSOR", where=where + "/sparse/indices")
    out = np.array(out, copy=True)
    out[indices] = values
    return out
