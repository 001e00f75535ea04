"""`usd_visibility.Inherited` answers as pxr does: each prim's visibility, purpose and path text,
computed once from its parent's instead of by walking every ancestor (O(depth) a prim: a
9,000-deep chain of Xforms took 75 s to import, now about 3)."""

from __future__ import annotations

import pytest

from hwtool.importers.usd_visibility import Inherited

Usd = pytest.importorskip("pxr.Usd")

LAYER = """#usda 1.0
def Xform "a" {
    def Xform "b" {
        uniform token purpose = "guide"
        def Xform "c" {
            def Mesh "m" {
            }
        }
        def "plain" {
            def Xform "d" {
                uniform token purpose = "render"
                def Xform "e" {
                }
            }
        }
    }
    def Xform "hide" {
        token visibility = "invisible"
        def Xform "f" {
            def Scope "g" {
                def Mesh "h" {
                }
            }
        }
    }
    def Xform "proxy" {
        uniform token purpose = "proxy"
        def Material "mat" {
            def Xform "i" {
            }
        }
    }
}
def Xform "top" {
    token visibility = "invisible"
}
def "untyped" {
    def Xform "j" {
        def Xform "k" {
        }
    }
}
"""


@pytest.mark.parametrize("switched", [set(), {"/a/hide/f"}])
def test_inherited_state_is_what_pxr_computes(tmp_path, switched):
    from pxr import UsdGeom

    path = tmp_path / "t.usda"
    path.write_text(LAYER)
    stage = Usd.Stage.Open(str(path))
    time = Usd.TimeCode.EarliestTime()
    inherited = Inherited(time, set(switched))
    for prim in stage.Traverse():             # parents first, as the importer's walk
        imageable = UsdGeom.Imageable(prim)
        assert inherited.path(prim) == str(prim.GetPath())
        if not imageable:
            continue
        want_hidden = imageable.ComputeVisibility(time) == UsdGeom.Tokens.invisible
        if switched and any(str(prim.GetPath()).startswith(s) for s in switched):
            want_hidden = False                # a switch's frames and what is below them count as shown
        assert inherited.hidden(prim) == want_hidden, prim.GetPath()
        assert inherited.purpose(imageable) == imageable.ComputePurpose(), prim.GetPath()
