"""Time-sampled USD visibility as a TLoop: siblings shown one at a time (spec 7.10).

HoloWeb switches what is drawn only through a TLoop, the first child of a
group showing one of the group's other children at a time, chosen by alpha
(``1 + floor(alpha (n - 1) + 0.49)``, `model.animation.tloop_index`).  USD
switches by ``visibility`` time samples (held values).  hwtool's USD export
writes a TLoop's frames that way: sibling prims each with visibility samples,
exactly one visible at any time.  `switch_cycle` recognizes such siblings --
every imageable child of a prim has visibility samples, exactly one is
visible at every sample, they first show in child order starting with the
first -- and finds the TLoop that shows the same child on every interval
between samples: its cycle from the first switch (child 1 gives way to child
2 at alpha 0.51 / (n - 1)), looping when the first child comes back, else
one-shot (USD holds the last sample).  Anything else keeps its rest
visibility (the caller warns).  `Inherited` says which prims the walk skips as
hidden (and their purpose), once per prim.
"""

from __future__ import annotations

import numpy as np

from ..model import TLoop, Waveform
from ..model import animation as anim

MAX_CHECKS = 1_000_000   # children x samples examined for one prim


def _frames(prim) -> list:
    from pxr import UsdGeom

    return [c for c in prim.GetChildren() if c.IsA(UsdGeom.Imageable)]


def first_sample(prim) -> float:
    """The earliest visibility sample among `prim`'s imageable children (time code)."""
    from pxr import UsdGeom

    return min(float(t) for c in _frames(prim) for t in UsdGeom.Imageable(c).GetVisibilityAttr().GetTimeSamples())


def switch_cycle(prim, t0: float | None, tcps: float) -> tuple[float, bool] | None:
    """(seconds per cycle, looping) of the TLoop that shows `prim`'s imageable children as their
    visibility samples do (time codes to seconds: (code - t0) / tcps, t0 None: the first sample);
    None when they are not such siblings or no TLoop fits."""
    from pxr import UsdGeom

    kids = _frames(prim)
    if len(kids) < 2:
        return None
    attrs = [UsdGeom.Imageable(c).GetVisibilityAttr() for c in kids]
    samples = [attr.GetTimeSamples() for attr in attrs]
    if not all(samples) or sum(len(s) for s in samples) < 3:
        return None
    codes = sorted({float(t) for s in samples for t in s})
    if len(codes) * len(kids) > MAX_CHECKS:
        return None
    shown = np.array([[attr.Get(code) != UsdGeom.Tokens.invisible for attr in attrs] for code in codes])
    if not np.all(shown.sum(axis=1) == 1):
        return None
    seq = np.argmax(shown, axis=1)
    firsts = [int(np.argmax(seq == k)) if np.any(seq == k) else -1 for k in range(len(kids))]
    if seq[0] != 0 or min(firsts) < 0 or firsts != sorted(firsts):
        return None
    seconds = (np.asarray(codes) - (codes[0] if t0 is None else t0)) / tcps
    n = len(kids)
    switch = seconds[firsts[1]]           # child 1 gives way to child 2 at alpha 0.51 / (n - 1)
    if not switch > 0:
        return None
    cycle = float(switch * (n - 1) / 0.51)
    comes_back = bool(np.any((seq[1:] == 0) & (seq[:-1] != 0)))
    op = TLoop(forward_time=cycle, backward_time=0.0,
               waveform=Waveform.LOOP_FORWARD if comes_back else Waveform.ONE_SHOT_FORWARD)
    # each interval between samples shows its child throughout (checked just inside both ends; the
    # switch itself falls on a sample); after the last sample USD holds, the TLoop goes on
    ends = np.append(seconds[1:], seconds[-1])
    for start, end, child in zip(seconds, ends, seq):
        inset = 1e-6 * max(1.0, abs(start), abs(end))
        inset = min(inset, 0.25 * (end - start)) if end > start else inset
        for t in ({start + inset, end - inset} if end > start else {start + inset}):
            if anim.tloop_index(anim.alpha(op, max(t, 0.0)), n + 1) != child + 1:
                return None
    return cycle, comes_back


class Inherited:
    """Visibility, purpose and the path's text, which a prim has from its ancestors, each computed
    once per prim from its parent's (the walk asks for parents first).  pxr's ComputeVisibility and
    ComputePurpose walk every ancestor, and it builds a path's text anew: O(depth) a prim, a
    9,000-deep chain of Xforms took 75 s."""

    def __init__(self, time, switched: set[str]):
        self.time = time
        self.switched = switched       # the reader's set, which grows during the walk (`forget`)
        self.hidden_of: dict = {}      # Sdf.Path -> bool
        self.purpose_of: dict = {}     # Sdf.Path -> UsdGeom.Imageable.PurposeInfo
        self.text_of: dict = {}        # Sdf.Path -> str(path), the strings the nodes keep anyway

    def forget(self) -> None:
        """`switched` changed: answers given before may no longer hold."""
        self.hidden_of.clear()

    def hidden(self, prim) -> bool:
        """Whether `prim` is invisible at `time`: its own visibility or an ancestor's, except that the
        frames of a switch (paths in `switched`) and what is below them count as visible."""
        from pxr import UsdGeom

        chain, p, answer = [], prim, False
        while p and p.IsValid() and not p.IsPseudoRoot():
            key = p.GetPath()
            if key in self.hidden_of:
                answer = self.hidden_of[key]
                break
            if self.switched and str(key) in self.switched:
                break
            imageable = UsdGeom.Imageable(p)
            if imageable and imageable.GetVisibilityAttr().Get(self.time) == UsdGeom.Tokens.invisible:
                answer = True
                break
            chain.append(key)
            p = p.GetParent()
        if p and p.IsValid() and not p.IsPseudoRoot():
            self.hidden_of[p.GetPath()] = answer
        for key in chain:              # below the answering prim, each answers as it does
            self.hidden_of[key] = answer
        return answer

    def purpose(self, imageable) -> str:
        """`imageable.ComputePurpose()`, from its parent's purpose when the parent is imageable and known."""
        from pxr import UsdGeom

        prim = imageable.GetPrim()
        parent = prim.GetParent()
        known = self.purpose_of.get(parent.GetPath()) if parent and UsdGeom.Imageable(parent) else None
        info = imageable.ComputePurposeInfo(known) if known is not None else imageable.ComputePurposeInfo()
        self.purpose_of[prim.GetPath()] = info
        return info.purpose

    def path(self, prim) -> str:
        """`str(prim.GetPath())`, from its parent's text when known."""
        key = prim.GetPath()
        text = self.text_of.get(key)
        if text is None:
            above = self.text_of.get(key.GetParentPath())
            text = self.text_of[key] = f"{above}/{key.name}" if above is not None else str(key)
        return text
