"""Points and BasisCurves prims with a non-finite point are skipped with a warning at the prim, as
a Mesh is: they reached the encoder, whose refusal (HW-E-ENCODE-VALUE) named no prim (found by
hand; fixtures/fuzz/usd/points_and_curves_nan_error_without_location.usda)."""

from __future__ import annotations

from pathlib import Path

from hwtool.api import read_scene
from hwtool.diagnostics import Diagnostics

FILE = Path(__file__).resolve().parents[2] / "fixtures" / "fuzz" / "usd" / \
    "points_and_curves_nan_error_without_location.usda"


def test_non_finite_points_and_curves_are_skipped_where_they_are():
    diag = Diagnostics(echo=False)
    read_scene(FILE, diag=diag)
    assert sorted((i.code, i.where) for i in diag.issues if "non-finite" in i.message) == [
        ("HW-W-USD-TOPOLOGY", "/c"), ("HW-W-USD-TOPOLOGY", "/p")]
