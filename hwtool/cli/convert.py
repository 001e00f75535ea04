"""`hwtool convert IN -o OUT`: any supported input to any supported output."""

from __future__ import annotations

from pathlib import Path

import click

from .common import emit_json, limit_options, run


def _fractions(ctx, param, value):
    if value is None:
        return None
    try:
        levels = tuple(float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter("expected comma-separated fractions, e.g. 1,0.5,0.25")
    if not levels or any(not 0 < f <= 1 for f in levels):
        raise click.BadParameter("each level is a fraction of triangles kept, in (0, 1]")
    return levels


def _given(names) -> frozenset[str]:
    """Which of the options `names` the user stated (command line or environment)."""
    ctx = click.get_current_context()
    return frozenset(n for n in names if ctx.get_parameter_source(n) not in (
        click.core.ParameterSource.DEFAULT, click.core.ParameterSource.DEFAULT_MAP, None))


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("source", type=click.Path(path_type=Path, dir_okay=False))
@click.option("-o", "--output", "target", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help="Output file; its extension picks the format.")
@click.option("-f", "--format", "format_name", default=None,
              help="Output format name when the extension does not say (hwb, hwt, glb, gltf, obj, usd, cg).")
@click.option("-p", "--position-bits", type=click.IntRange(1, 16), default=16, show_default=True,
              help="Quantization of positions, bits per axis in the normalized cube.")
@click.option("-n", "--normal-bits", type=click.IntRange(0, 6), default=6, show_default=True,
              help="Quantization of normals, bits per angle of the sextant/octant table.")
@click.option("-c", "--color-bits", type=click.IntRange(1, 16), default=8, show_default=True,
              help="Quantization of colors, bits per channel.")
@click.option("--animation", default=None, help="Animation clip to import, by name or index (default: the first).")
@click.option("--loop/--once", default=True, show_default=True, help="Imported animation loops, or plays once.")
@click.option("--bake-fps", type=click.FloatRange(min=0, min_open=True), default=30.0, show_default=True,
              help="Frame rate at which skinned and morph animation is baked into a TLoop.")
@click.option("--bake/--no-bake", default=True, show_default=True,
              help="Bake skinned/morph animation, or keep the rest pose with a warning.")
@click.option("--lod", callback=_fractions, default=None,
              help="Build LOD chains: fractions of triangles kept per level, e.g. 1,0.5,0.25,0.1.")
@click.option("--lod-error", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Build LOD levels by maximum geometric error instead (fraction of bounding-box diagonal).")
@click.option("--obj-meters-per-unit", type=click.FloatRange(min=0, min_open=True), default=1.0,
              show_default=True, help="Length of one OBJ unit in metres (OBJ has no units), read and written.")
@click.option("--allow-external", is_flag=True, help="Let referenced files resolve outside the input's folder.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON report on stdout.")
@click.option("--report", "report_path", type=click.Path(path_type=Path, dir_okay=False), default=None,
              help="Also write the JSON report to this file.")
@limit_options
@run
def command(source, target, format_name, position_bits, normal_bits, color_bits, animation, loop,
            bake_fps, bake, lod, lod_error, obj_meters_per_unit, allow_external, as_json, report_path,
            limits):
    """Convert SOURCE to the format of the output's extension.

    \b
    Inputs:  .hwb .hwt .glb .gltf .obj .usd .usda .usdc .usdz .cg .ply .stl .off
    Outputs: .hwb .hwt .glb .gltf .obj .usd .usda .usdc .usdz .cg
    """
    from ..api import convert
    from ..atomic import write_text
    from ..diagnostics import Diagnostics
    from ..options import ConvertOptions
    from ..report import Report

    if lod is not None and lod_error is not None:
        raise click.UsageError("--lod and --lod-error are alternatives; give one")
    options = ConvertOptions(position_bits=position_bits, normal_bits=normal_bits,
                             color_bits=color_bits, allow_external=allow_external,
                             animation=animation, loop=loop, bake_fps=bake_fps, bake=bake,
                             lod=lod, lod_error=lod_error, obj_meters_per_unit=obj_meters_per_unit,
                             limits=limits, given_bits=_given(("position_bits", "normal_bits", "color_bits")))
    diag = Diagnostics()
    report = Report("convert")
    report.input, report.output = str(source), str(target)
    report.extra["options"] = {"position_bits": position_bits, "normal_bits": normal_bits,
                               "color_bits": color_bits}
    with report.timed("total"):
        report.stats = convert(source, target, options, diag, format_name)
    if as_json or report_path:
        text = report.dumps(diag)
        if report_path:
            write_text(report_path, text)
        if as_json:
            emit_json(text)
    return 0
