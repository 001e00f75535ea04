"""The validation issue codes: one stable code per rule, with its severity and meaning.

`hwtool.model.validate` reports only codes listed here; docs/object-model.md
lists them too (a test keeps the two in step).  Severity: *error* for what the
spec states as a must (or what makes a file meaningless), *warning* for what
is legal but does nothing or is likely a mistake, *info* for advice.
"""

from __future__ import annotations

from ..diagnostics import Severity

E, W, I = Severity.ERROR, Severity.WARNING, Severity.INFO

ISSUES: dict[str, tuple[Severity, str]] = {
    # structure (spec 3.1, 6.4.1)
    "HW-W-EMPTY-SCENE": (W, "the scene has no HRoot"),
    "HW-E-ROOT-KIND": (E, "a top-level node is not an HRoot (every other kind needs a parent)"),
    "HW-E-HROOT-PARENT": (E, "an HRoot has a parent (HRoots are only at the top)"),
    "HW-E-NODE-CYCLE": (E, "a node is its own ancestor"),
    "HW-E-NODE-SHARED": (E, "a node has more than one parent (the file form is a tree)"),
    "HW-E-NOT-A-NODE": (E, "a child or reference is not a node"),
    "HW-I-UNKNOWN-KIND": (I, "a record of a kind this hwtool does not know, kept unchanged and not checked"),
    "HW-W-DEPTH": (W, "the tree is deeper than the configured depth limit"),
    "HW-E-COMPONENT": (E, "a component has the wrong type or is out of its type's range"),
    "HW-E-NONFINITE": (E, "a number is NaN or infinite"),
    # annotation flags (spec 6.2-6.4, 6.4.3, 7.2)
    "HW-E-FLAG-UNKNOWN": (E, "flags has bits no annotation uses"),
    "HW-E-FLAG-KIND": (E, "an annotation that does not apply to this kind"),
    "HW-E-FLAG-TRANSFORM-CONFLICT": (E, "more than one of CONSTANT/STATIC/DYNAMIC_TRANSFORM"),
    "HW-E-FLAG-ANI-CONFLICT": (E, "both ELE_ANI_XFORM and ELE_ANI_ATTR"),
    "HW-E-ELE-ANI-MISSING": (E, "the first child is an elemental operator but ELE_ANI_PRESENT is not set"),
    "HW-E-ELE-ANI-SPURIOUS": (E, "ELE_ANI_PRESENT (or _XFORM/_ATTR) is set but the first child is no operator"),
    "HW-E-ELE-ANI-XFORM": (E, "ELE_ANI_XFORM disagrees with the first child (PPath, RPath, PRPath, Scaler)"),
    "HW-E-ELE-ANI-ATTR": (E, "ELE_ANI_ATTR disagrees with the first child (Colorer, Opacator)"),
    "HW-E-CONSTANT-TRANSFORM-ANIMATED": (E, "CONSTANT_TRANSFORM on a group whose transform an operator animates"),
    "HW-W-INSTANCE-FLAG": (W, "an Instance without the INSTANCE annotation"),
    "HW-I-DB-ORG-CULL-SEP": (I, "DB_ORG without CULL_SEP (spec 6.4: almost always both)"),
    "HW-I-DB-ORG-DEPTH": (I, "a DB_ORG group below a group that is not DB_ORG (6.4: upper levels only)"),
    # placement of special children (spec 3.1, 7.3, 8.3, 8.8)
    "HW-W-OPERATOR-NOT-FIRST": (W, "an elemental operator that is not the first child of a group has no effect"),
    "HW-W-OPERATOR-HROOT": (W, "a transform operator under an HRoot, which has no transform to animate"),
    "HW-W-EPS-NOT-FIRST": (W, "an EnvironmentProximitySphere that is not the first child of a group has no effect"),
    "HW-W-ASPECT-UNSCOPED": (W, "an aspect outside every EnvironmentProximitySphere is never active"),
    # transforms (spec 4.2)
    "HW-E-QUAT-NORM": (E, "a rotation quaternion is not normalized"),
    "HW-E-SCALE": (E, "a scale is not positive"),
    # elemental animation operators (spec 7.1-7.13)
    "HW-E-ALPHA-EMPTY": (E, "a spline operator without control points"),
    "HW-E-ALPHA-START": (E, "the first control alpha is not 0"),
    "HW-E-ALPHA-END": (E, "the last control alpha is not 1"),
    "HW-E-ALPHA-ORDER": (E, "control alphas decrease"),
    "HW-E-ANI-TIME": (E, "a negative forward/backward time or wait"),
    "HW-W-ANI-ZERO-PERIOD": (W, "a looping waveform whose cycle lasts 0 seconds"),
    "HW-E-SCALER-VALUE": (E, "a Scaler control scale is not positive"),
    "HW-W-COLOR-RANGE": (W, "a color component outside 0..1"),
    "HW-W-OPACITY-RANGE": (W, "an opacity outside 0..1"),
    "HW-E-LOD-ORDER": (E, "LOD distances increase (they must decrease)"),
    "HW-W-LOD-EQUAL": (W, "two equal LOD distances: a level can never show"),
    "HW-E-LOD-NEGATIVE": (E, "a negative LOD distance"),
    "HW-W-LOD-CHILDREN": (W, "the number of LOD distances differs from the number of levels (other children)"),
    "HW-W-SWITCH-EMPTY": (W, "a TLoop or LOD whose group has no other child to show"),
    "HW-W-MOVIE-FRAMES": (W, "a Movie without frames, or a frame that is no PNG/JPEG/GIF file"),
    "HW-E-MOVIE-FRAME-TIME": (E, "a Movie or Sound natural time per frame/sample that is not positive"),
    "HW-W-SOUND-AUDIO": (W, "a Sound without audio data, or audio that is no WAV/AU/AIFF file"),
    "HW-W-SOUND-VOLUME": (W, "a Sound volume outside 0..1 or a negative attenuation"),
    # aspects (spec 8.3-8.7)
    "HW-E-LIGHT-NUMBER": (E, "a light number outside 0..7"),
    "HW-E-LIGHT-ANGLE": (E, "a spot light angle outside 0..pi/2"),
    "HW-E-LIGHT-ATTENUATION": (E, "a negative light attenuation"),
    "HW-W-LIGHT-EXPONENT": (W, "a spot exponent outside 0..128"),
    "HW-E-FOG-SCALE": (E, "a fog scale outside 0..1"),
    "HW-E-DISTANCE": (E, "a negative fog/clip distance, or a clip front distance of 0"),
    "HW-W-RANGE-ORDER": (W, "a fog/clip rear distance in front of the front distance (same policy and world)"),
    "HW-E-FADE-LEVEL": (E, "a fade level outside 0..1"),
    "HW-E-RAMP": (E, "a background ramp whose t values do not run 0 -> 1 without decreasing"),
    # appearance (spec 6.4.3, 9.1)
    "HW-E-INDEX-ZERO": (E, "a Material or Texture with index 0 (0 means none)"),
    "HW-E-INDEX-DUPLICATE": (E, "two Materials (or Textures) with the same index in one group"),
    "HW-E-MATERIAL-UNRESOLVED": (E, "a material index that names no Material in scope"),
    "HW-E-TEXTURE-UNRESOLVED": (E, "a texture index that names no Texture in scope"),
    "HW-E-TEXTURE-SOURCE": (E, "a Texture needs exactly one of uri and image"),
    "HW-W-TEXTURE-IMAGE": (W, "an embedded texture image that is no PNG/JPEG file"),
    "HW-E-TEXTURE-SCALE": (E, "a Texture whose texture coordinate scale is not positive and finite"),
    "HW-W-SHININESS": (W, "a shininess outside 0..128"),
    "HW-W-TEXCOORDS-MISSING": (W, "a Geom with a texture index whose geometry has no texture coordinates"),
    # spheres, links, Java (spec 8.8-8.10, 10.1)
    "HW-E-RADIUS": (E, "a radius that is not positive"),
    "HW-E-LINK-URI": (E, "a Link without a URI"),
    "HW-W-LINK-EXTERNAL": (W, "a Link URI that is absolute, has a scheme or climbs out with '..'"),
    "HW-W-JAVA-CODE": (W, "a Java node without source and byte code, or without a routine name"),
    "HW-W-JAVA-BYTECODE": (W, "Java byte code that is no class file (0xCAFEBABE)"),
    # references (spec 3.2, 6.3, 9.1, 10.1)
    "HW-E-REF-UNRESOLVED": (E, "a reference to a node that is not in the scene"),
    "HW-E-REF-READ-DISABLED": (E, "a reference into a READ_DISABLED subtree"),
    "HW-E-INSTANCE-PROTOTYPE": (E, "an Instance without a Prototype, or referring to another kind"),
    "HW-E-INSTANCE-ARGUMENTS": (E, "an Instance whose arguments do not match its prototype's parameters"),
    "HW-E-INSTANCE-NESTED-PROTOTYPE": (E, "a Prototype passed inside an Instance's arguments"),
    "HW-E-INSTANCE-RECURSIVE": (E, "a Prototype that instances itself, directly or through others"),
    "HW-E-PROTOTYPE-PARAMETER": (E, "a Prototype parameter that is not a node of its own subtree"),
}
