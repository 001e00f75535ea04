"""The ten elemental animation operators (spec 7.1-7.13, Tables 7-1 ... 7-10).

Every operator has the timing components of Table 7-1 (`ElementalOperator`)
and then its own.  Control arrays are RECORDS: a tuple of tuples, one per
control point, alpha first; the struct layout says which columns are double
(``d``) and which single (``f``) precision.  The spec's "Number of control
points" component is the length of the array and is not stored separately.

An operator acts on the group whose *first child* it is, and that group's
ELE_ANI_* flags say so (spec 3.1, 6.4); the semantics (time -> alpha -> value)
are in `hwtool.model.animation`.
"""

from __future__ import annotations

import dataclasses

from .enums import SoundType, Waveform
from .fields import CType, component
from .node import Located


@dataclasses.dataclass(eq=False, repr=False)
class ElementalOperator(Located):
    """The common components of every elemental animation operator (Table 7-1, spec 7.1.3-7.1.4).

    Times are vworld seconds (f64, spec 4.3).  The alpha waveform starts at
    ``time_zero + phase``.  Defaults: a looping forward waveform of one second.
    """

    time_zero: float = component(CType.F64, 0.0, spec="Time Zero")
    phase: float = component(CType.F64, 0.0, spec="Phase")
    forward_time: float = component(CType.F64, 1.0, spec="Forward Time")
    backward_time: float = component(CType.F64, 1.0, spec="Backward Time")
    forward_wait: float = component(CType.F64, 0.0, spec="Forward Wait")
    backward_wait: float = component(CType.F64, 0.0, spec="Backward Wait")
    waveform: Waveform = component(CType.ENUM, Waveform.LOOP_FORWARD, enum=Waveform,
                                   spec="Sequencing waveform")


@dataclasses.dataclass(eq=False, repr=False)
class PPath(ElementalOperator):
    """Relative movement along a path of (alpha, x, y, z) points (Table 7-2, spec 7.4).

    The group's contents are offset, in the group's own frame, by the
    interpolated point minus the first point, so alpha 0 causes no change
    even when the first point is not 0 0 0 (spec 7.4: the move is relative).
    """

    KIND = "PPath"
    KIND_ID = 16

    points: tuple = component(CType.RECORDS, (), layout="dddd", spec="Array of a,x,y,z points")


@dataclasses.dataclass(eq=False, repr=False)
class RPath(ElementalOperator):
    """Orientation along (alpha, qx, qy, qz, qw) points, relative to the group's (Table 7-3, spec 7.5)."""

    KIND = "RPath"
    KIND_ID = 17

    points: tuple = component(CType.RECORDS, (), layout="dffff", spec="Array of a,x,y,z,w points")


@dataclasses.dataclass(eq=False, repr=False)
class PRPath(ElementalOperator):
    """Position and orientation along (alpha, x, y, z, qx, qy, qz, qw) points (Table 7-4, spec 7.6)."""

    KIND = "PRPath"
    KIND_ID = 18

    points: tuple = component(CType.RECORDS, (), layout="ddddffff", spec="Array of a, pos, quat points")


@dataclasses.dataclass(eq=False, repr=False)
class Scaler(ElementalOperator):
    """Relative scale along (alpha, scale) points, multiplying the group's scale (Table 7-5, spec 7.7)."""

    KIND = "Scaler"
    KIND_ID = 19

    points: tuple = component(CType.RECORDS, (), layout="dd", spec="Array of a,scale points")


@dataclasses.dataclass(eq=False, repr=False)
class Colorer(ElementalOperator):
    """Current color of the group's other elements along (alpha, r, g, b) points (Table 7-6, spec 7.8).

    The color replaces the base color of the group's non-WRITE_DISABLED
    geometry descendants (spec 7.3).
    """

    KIND = "Colorer"
    KIND_ID = 20

    points: tuple = component(CType.RECORDS, (), layout="dfff", spec="Array of a,r,g,b points")


@dataclasses.dataclass(eq=False, repr=False)
class Opacator(ElementalOperator):
    """Current opacity of the group's other elements along (alpha, opacity) points (Table 7-7, spec 7.9)."""

    KIND = "Opacator"
    KIND_ID = 21

    points: tuple = component(CType.RECORDS, (), layout="df", spec="Array of a,opacity points")


@dataclasses.dataclass(eq=False, repr=False)
class TLoop(ElementalOperator):
    """Shows one of the group's other children, chosen by alpha (spec 7.10).

    index = 1 + floor(alpha * (number_of_children - 1) + 0.49), clamped to the
    last child (`animation.tloop_index`).  No components beyond Table 7-1.
    """

    KIND = "TLoop"
    KIND_ID = 22


@dataclasses.dataclass(eq=False, repr=False)
class Movie(ElementalOperator):
    """A sequence of 2D images shown in space as alpha goes 0 -> 1 (Table 7-8, spec 7.11).

    hwtool's decisions: each frame is a complete image file (PNG, JPEG or GIF,
    recognized by its magic bytes); frame k is shown for alpha in the k-th of
    len(frames) equal steps (rounded like TLoop).  The image lies in the local
    XY plane facing +Z, centred on the origin, one local unit per pixel.
    `frame_time` is the natural inter-frame time in seconds.
    """

    KIND = "Movie"
    KIND_ID = 23

    frame_time: float = component(CType.F32, 1.0 / 30.0, spec="Natural Frame Rate")
    frames: tuple = component(CType.BYTES_LIST, (), spec="2D image sequence")


@dataclasses.dataclass(eq=False, repr=False)
class Sound(ElementalOperator):
    """Audio emitted from the operator's location as alpha goes 0 -> 1 (Table 7-9, spec 7.12).

    hwtool's decisions: `audio` is one complete audio file (WAV, AU or AIFF,
    recognized by magic bytes); `sample_time` is the natural time per sample
    in seconds; the attenuation factor, which the spec leaves untyped, is a
    single precision value like the attenuation distance: gain =
    volume / (1 + attenuation_factor * max(0, d - attenuation_distance)).
    CONE sounds radiate along the local -Z axis.
    """

    KIND = "Sound"
    KIND_ID = 24

    sample_time: float = component(CType.F32, 1.0 / 44100.0, spec="Natural Sample Rate")
    sound_type: SoundType = component(CType.ENUM, SoundType.POINT, enum=SoundType, spec="Sound type")
    attenuation_factor: float = component(CType.F32, 0.0, spec="Attenuation Factor")
    attenuation_distance: float = component(CType.F32, 0.0, spec="Attenuation Distance")
    volume: float = component(CType.F32, 1.0, spec="Volume")
    audio: bytes = component(CType.BYTES, b"", spec="AudioData")


@dataclasses.dataclass(eq=False, repr=False)
class LOD(ElementalOperator):
    """Level of detail: shows one of the group's other children by distance (Table 7-10, spec 7.13).

    `distances` decrease monotonically.  The shown child is the index of the
    first distance smaller than the viewer's distance; index 0 (the LOD
    itself) means "show nothing" (`animation.lod_child`).  The distance is
    measured from the viewer to the LOD's own location, in the LOD's parent's
    units.  The timing components are unused.
    """

    KIND = "LOD"
    KIND_ID = 25

    distances: tuple = component(CType.F64_LIST, (), spec="Array of distances")


TRANSFORM_OPERATORS = (PPath, RPath, PRPath, Scaler)
ATTRIBUTE_OPERATORS = (Colorer, Opacator)
SWITCH_OPERATORS = (TLoop, LOD)
SPLINE_OPERATORS = TRANSFORM_OPERATORS + ATTRIBUTE_OPERATORS
