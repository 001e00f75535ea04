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
visibility (the caller warns).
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


def hidden(prim, time, switched: set[str]) -> bool:
    """Whether `prim` is invisible at `time`: its own visibility or an ancestor's, except that the
    frames of a switch (paths in `switched`) and what is below them count as visible."""
    from pxr import UsdGeom

    if not switched:
        return UsdGeom.Imageable(prim).ComputeVisibility(time) == UsdGeom.Tokens.invisible
    p = prim
    while p and p.IsValid() and not p.IsPseudoRoot():
        if str(p.GetPath()) in switched:
            return False
        imageable = UsdGeom.Imageable(p)
        if imageable and imageable.GetVisibilityAttr().Get(time) == UsdGeom.Tokens.invisible:
            return True
        p = p.GetParent()
    return False
