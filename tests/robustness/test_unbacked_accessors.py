"""glTF accessors without a bufferView are zeros no byte of the file backs (glTF 2.0 section
3.6.2.3): they may declare at most one element per byte of the asset's buffers (at least
`UNBACKED_FLOOR`), so a 267-byte file can no longer ask for 50,000,000 zero positions (2.7 GB,
MemoryError: fixtures/fuzz/gltf/accessor_50M_zeros_without_bufferview_memoryerror.gltf, found
by hand).  Sparse morph targets over a real mesh, what such accessors are for, still read.
"""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np
import pytest

from hwtool.diagnostics import Diagnostics
from hwtool.errors import HwError
from hwtool.importers.gltf_accessors import UNBACKED_FLOOR, read_accessor
from hwtool.importers.gltf_container import open_asset
from hwtool.options import ConvertOptions

FUZZ = Path(__file__).resolve().parents[2] / "fixtures" / "fuzz" / "gltf"


def _asset(tmp_path, accessors: list[dict], data: bytes):
    doc = {"asset": {"version": "2.0"},
           "buffers": [{"byteLength": len(data),
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
           "bufferViews": [{"buffer": 0, "byteLength": len(data)}], "accessors": accessors}
    path = tmp_path / "a.gltf"
    path.write_text(json.dumps(doc))
    return open_asset(path, ConvertOptions(), Diagnostics(echo=False))


def test_fifty_million_zero_positions_are_refused_before_allocation():
    asset = open_asset(FUZZ / "accessor_50M_zeros_without_bufferview_memoryerror.gltf", ConvertOptions(),
                       Diagnostics(echo=False))
    with pytest.raises(HwError) as info:
        read_accessor(asset, 0)
    assert (info.value.code, info.value.where) == ("HW-E-GLTF-ACCESSOR-LENGTH", "/accessors/0")


def test_sparse_morph_target_without_a_buffer_view_still_reads(tmp_path):
    # three positions, then a sparse target moving vertex 2: indices (u16, padded) and one VEC3
    data = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<HH", 2, 0) + struct.pack("<3f", 0, 0, 5)
    asset = _asset(tmp_path, [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
        {"componentType": 5126, "count": 3, "type": "VEC3",
         "sparse": {"count": 1, "indices": {"bufferView": 0, "byteOffset": 36, "componentType": 5123},
                    "values": {"bufferView": 0, "byteOffset": 40}}}], data)
    assert np.array_equal(read_accessor(asset, 1), [[0, 0, 0], [0, 0, 0], [0, 0, 5]])


@pytest.mark.parametrize("count, refused", [(UNBACKED_FLOOR, False), (UNBACKED_FLOOR + 1, True)])
def test_the_floor_holds_for_small_files(tmp_path, count, refused):
    asset = _asset(tmp_path, [{"componentType": 5126, "count": count, "type": "SCALAR"}], bytes(4))
    if refused:
        with pytest.raises(HwError, match="without a bufferView"):
            read_accessor(asset, 0)
    else:
        assert read_accessor(asset, 0).shape == (count, 1)
