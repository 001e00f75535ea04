"""USD materials to `SourceMaterial`/`SourceTexture`: UsdPreviewSurface and displayColor.

What the Geom's material and texture indices point at (spec 6.4.3, 9.1).

A prim's material is its bound UsdShade material (`ComputeBoundMaterial`,
so inherited and collection bindings count).  Its UsdPreviewSurface inputs map
to the metallic-roughness SourceMaterial: diffuseColor -> base colour (a
connected UsdUVTexture gives the base-colour texture, its original image
bytes read through Ar so images inside a .usdz work), opacity -> alpha (with
opacityThreshold > 0 meaning MASK, opacity < 1 meaning BLEND), emissiveColor,
metallic, roughness.  Other shaders (MaterialX, renderer-specific) fall back
to the prim's displayColor, with one warning per material.

Without a bound material, a constant displayColor/displayOpacity becomes a
material of that colour (one per distinct colour), so grey-box USD files keep
their colours.  Texture files resolve only inside the input's folder unless
`options.allow_external`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Ar, UsdGeom, UsdShade

from ..diagnostics import Diagnostics
from ..inputfile import is_pipe_or_device
from .scenebuild_source import SourceMaterial, SourceTexture
from .usd_stage import attr_floats, attr_value, float_rows


class MaterialTable:
    """Materials and textures of one stage, created on first use, in first-use order."""

    def __init__(self, root: Path, options, diag: Diagnostics, time):
        self.root = root.resolve()
        self.options = options
        self.diag = diag
        self.time = time
        self.materials: list = []
        self.textures: list = []
        self._by_key: dict = {}
        self._texture_by_path: dict[str, int] = {}

    def material_of(self, prim) -> int | None:
        """The material index for a gprim or GeomSubset prim (None: no material, no colour)."""
        bound, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        if bound:
            key = ("material", str(bound.GetPath()))
            if key not in self._by_key:
                self._by_key[key] = self._add(self._preview_surface(bound, prim))
            return self._by_key[key]
        color, opacity = self._display_color(prim)
        if color is None and opacity is None:
            return None
        color = color if color is not None else (1.0, 1.0, 1.0)
        opacity = 1.0 if opacity is None else opacity
        key = ("displayColor", tuple(round(c, 6) for c in color), round(opacity, 6))
        if key not in self._by_key:
            self._by_key[key] = self._add(SourceMaterial(
                name="displayColor", base_color=(*color, opacity), metallic=0.0, roughness=1.0,
                alpha_mode="BLEND" if opacity < 1.0 else "OPAQUE"))
        return self._by_key[key]

    def _add(self, material) -> int:
        self.materials.append(material)
        return len(self.materials) - 1

    def _display_color(self, prim):
        """Constant displayColor and displayOpacity of a prim (or its parent mesh for a subset)."""
        target = prim
        if prim.GetTypeName() == "GeomSubset":
            target = prim.GetParent()
        api = UsdGeom.PrimvarsAPI(target)
        color = opacity = None
        pv = api.GetPrimvar("displayColor")
        if pv and pv.HasValue() and pv.GetInterpolation() == "constant":
            values = float_rows(pv.ComputeFlattened(self.time), 3)   # None: absent or corrupt
            if values is not None:
                color = tuple(float(c) for c in values[0])
        pv = api.GetPrimvar("displayOpacity")
        if pv and pv.HasValue() and pv.GetInterpolation() == "constant":
            values = float_rows(pv.ComputeFlattened(self.time), 1)
            if values is not None:
                opacity = float(values[0, 0])
        return color, opacity

    def _preview_surface(self, material, prim):
        name = material.GetPrim().GetName()
        shader, _, _ = material.ComputeSurfaceSource()
        if not shader or shader.GetIdAttr().Get() != "UsdPreviewSurface":
            color, opacity = self._display_color(prim)
            self.diag.warn("HW-W-USD-SHADER", f"material '{name}' has no UsdPreviewSurface; "
                           "using the display colour", where=str(material.GetPath()))
            color = color or (0.8, 0.8, 0.8)
            opacity = 1.0 if opacity is None else opacity
            return SourceMaterial(name=name, base_color=(*color, opacity), metallic=0.0,
                                  roughness=1.0, alpha_mode="BLEND" if opacity < 1 else "OPAQUE")

        def value(input_name, default, width=1):
            """A float or `width` floats; a corrupt value of another type is HW-E-USD-TYPE."""
            inp = shader.GetInput(input_name)
            return attr_floats(inp.GetAttr(), self.time, default, width) if inp else default

        diffuse = value("diffuseColor", (0.18, 0.18, 0.18), 3)
        texture = None
        inp = shader.GetInput("diffuseColor")
        if inp and inp.HasConnectedSource():
            texture, fallback = self._texture(inp, name)
            if texture is not None:
                diffuse = (1.0, 1.0, 1.0)
            elif fallback is not None:
                diffuse = fallback
        opacity = value("opacity", 1.0)
        threshold = value("opacityThreshold", 0.0)
        mode = "MASK" if threshold > 0 else "BLEND" if opacity < 1.0 else "OPAQUE"
        emissive = value("emissiveColor", (0.0, 0.0, 0.0), 3)
        specular_workflow = value("useSpecularWorkflow", 0) == 1
        metallic = 0.0 if specular_workflow else value("metallic", 0.0)
        roughness = value("roughness", 0.5)
        return SourceMaterial(name=name, base_color=(*diffuse, opacity), emissive=emissive,
                              metallic=float(np.clip(metallic, 0, 1)),
                              roughness=float(np.clip(roughness, 0, 1)), alpha_mode=mode,
                              alpha_cutoff=threshold if threshold > 0 else 0.5, texture=texture)

    def _texture(self, inp, material_name: str):
        """(texture index or None, fallback rgb or None) of a connected UsdUVTexture."""
        sources = inp.GetConnectedSources()[0]
        if not sources:
            return None, None
        tex = UsdShade.Shader(sources[0].source.GetPrim())
        if not tex or tex.GetIdAttr().Get() != "UsdUVTexture":
            self.diag.warn("HW-W-USD-SHADER", f"material '{material_name}': diffuseColor is "
                           "driven by a shader network hwtool cannot evaluate; ignored")
            return None, None
        fallback = None
        fb = tex.GetInput("fallback")
        fb_value = float_rows(attr_value(fb.GetAttr())) if fb else None
        if fb_value is not None and fb_value.ndim == 1 and fb_value.size >= 3:   # else corrupt: absent
            fallback = tuple(float(c) for c in fb_value[:3])
        file_input = tex.GetInput("file")
        asset = attr_value(file_input.GetAttr(), self.time) if file_input else None
        if asset is None or not asset.path:
            return None, fallback
        resolved = asset.resolvedPath
        if not resolved:
            self.diag.warn("HW-W-USD-TEXTURE", f"material '{material_name}': texture "
                           f"'{asset.path}' not found")
            return None, fallback
        wrap = tuple(self._wrap(tex, f"wrap{axis}", material_name) for axis in "ST")
        key = f"{resolved}|{wrap[0]}|{wrap[1]}"
        if key in self._texture_by_path:
            return self._texture_by_path[key], fallback
        package = resolved.split("[", 1)[0]
        if not self.options.allow_external and not Path(package).resolve().is_relative_to(self.root):
            self.diag.warn("HW-W-USD-TEXTURE", f"material '{material_name}': texture "
                           f"'{asset.path}' is outside the input's folder (use --allow-external)")
            return None, fallback
        if is_pipe_or_device(package):   # Ar would wait for a writer for ever
            self.diag.warn("HW-W-USD-TEXTURE", f"material '{material_name}': texture "
                           f"'{asset.path}' is not a regular file (a pipe or a device)")
            return None, fallback
        handle = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(resolved))
        data = handle.GetBuffer() if handle else None
        if not data:
            self.diag.warn("HW-W-USD-TEXTURE", f"material '{material_name}': texture "
                           f"'{asset.path}' not readable")
            return None, fallback
        inner = resolved.rsplit("[", 1)[-1].rstrip("]") if "[" in resolved else resolved
        suffix = Path(inner).suffix.lower()
        mime = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}.get(suffix, "")
        self.textures.append(SourceTexture(name=Path(inner).name, data=bytes(data), mime_type=mime,
                                           uri=asset.path, wrap_s=wrap[0], wrap_t=wrap[1]))
        self._texture_by_path[key] = len(self.textures) - 1
        return self._texture_by_path[key], fallback

    def _wrap(self, tex, name: str, material_name: str) -> str:
        """A UsdUVTexture's wrapS/wrapT as a Texture wrap (spec 9.1): repeat, clamp or mirror;
        ``black`` (a black border HoloWeb has not) is clamped with a warning; ``useMetadata`` and
        an unset input repeat."""
        inp = tex.GetInput(name)
        value = attr_value(inp.GetAttr(), self.time) if inp else None
        value = str(value) if value is not None else "repeat"
        if value == "black":
            self.diag.warn("HW-W-USD-TEXTURE", f"material '{material_name}': texture {name} 'black' "
                           "is clamped (HoloWeb textures have no border colour)")
            return "clamp"
        return value if value in ("clamp", "mirror") else "repeat"
