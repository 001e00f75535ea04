"""`hwtool preview FILE -o OUT.png`: a software-rendered picture of the world at a time."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .common import emit_json, limit_options, run


def _size(ctx, param, value):
    try:
        w, h = (int(v) for v in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter("expected WIDTHxHEIGHT, e.g. 640x480")
    if not (1 <= w <= 8192 and 1 <= h <= 8192):
        raise click.BadParameter("width and height must be 1..8192")
    return w, h


def _samples(ctx, param, value):
    k = int(round(value ** 0.5))
    if value < 1 or k * k != value:
        raise click.BadParameter("samples per pixel must be a square: 1, 4, 9, 16, ...")
    return value


def parse_times(text: str) -> list[float]:
    """``START:STOP:STEP`` -> START, START+STEP, ... up to and including STOP."""
    try:
        start, stop, step = (float(v) for v in text.split(":"))
    except ValueError:
        raise click.BadParameter("expected START:STOP:STEP, e.g. 0:4:0.5")
    if step <= 0 or stop < start:
        raise click.BadParameter("STEP must be > 0 and STOP >= START")
    count = int((stop - start) / step + 1e-9) + 1
    if count > 100_000:
        raise click.BadParameter(f"{count} frames is too many (at most 100000)")
    return [start + i * step for i in range(count)]


class _Progress:
    """'frame i/n' on stderr, only when stderr is a terminal and the run has several frames."""

    def __init__(self, total: int):
        self.enabled = total > 1 and sys.stderr.isatty()
        self.total = total

    def step(self, i: int) -> None:
        if self.enabled:
            sys.stderr.write(f"\rframe {i + 1}/{self.total}")
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


@click.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("source", type=click.Path(path_type=Path, dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help="PNG to write; with several frames a base name (out.png -> out_0000.png ...) "
                   "or a printf pattern (frame_%04d.png).")
@click.option("-t", "--time", "time_", type=float, default=0.0, show_default=True,
              help="World time in seconds.")
@click.option("--times", default=None, help="Frames at START:STOP:STEP seconds (STOP included), e.g. 0:4:0.5.")
@click.option("--animate", is_flag=True, help="With --times or --turntable: one animated PNG instead of a sequence.")
@click.option("--camera", default=None, help="View from the TeleportTarget or AvatarSoul of this name.")
@click.option("--fit", is_flag=True, help="Automatic camera framing the scene's bounds (the default).")
@click.option("--turntable", type=click.IntRange(1, 3600), default=None,
              help="N frames orbiting the automatic camera once around the scene.")
@click.option("-s", "--size", default="640x480", show_default=True, callback=_size, help="Picture size WxH.")
@click.option("--samples", type=int, default=4, show_default=True, callback=_samples,
              help="Samples per pixel for anti-aliasing (1, 4, 9, 16).")
@click.option("--fov", type=click.FloatRange(1.0, 170.0), default=45.0, show_default=True,
              help="Vertical field of view in degrees.")
@click.option("--allow-external", is_flag=True, help="Let links and textures resolve outside the input's folder.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON report (cameras used, render times) on stdout.")
@limit_options
@run
def command(source, output, time_, times, animate, camera, fit, turntable, size, samples, fov,
            allow_external, as_json, limits):
    """Render SOURCE (any readable format) as a HoloWeb browser would show it.

    \b
      hwtool preview world.hwb -o world.png
      hwtool preview world.hwb -o walk.png --camera Entrance --time 2.5
      hwtool preview anim.glb -o anim.png --times 0:4:0.25 --animate
      hwtool preview model.obj -o spin.png --turntable 24 --animate
    """
    from ..api import read_scene
    from ..atomic import write_bytes
    from ..diagnostics import Diagnostics
    from ..errors import HwError, UsageError
    from ..options import ConvertOptions
    from ..preview.output import apng_bytes, png_bytes, sequence_path
    from ..preview.session import AZIMUTH, Previewer
    from ..report import Report

    if camera is not None and (fit or turntable):
        raise click.UsageError("--camera is an alternative to --fit and --turntable")
    if times is not None and turntable:
        raise click.UsageError("--times and --turntable are alternatives")
    if times is not None and click.get_current_context().get_parameter_source("time_") not in (
            click.core.ParameterSource.DEFAULT, None):
        raise click.UsageError("--time and --times are alternatives")
    width, height = size
    frames = [(t, AZIMUTH) for t in parse_times(times)] if times is not None else \
        [(time_, AZIMUTH + 360.0 * i / turntable) for i in range(turntable)] if turntable else [(time_, AZIMUTH)]
    if animate and len(frames) < 2:
        raise click.UsageError("--animate needs several frames (--times or --turntable)")
    if len(frames) > 1 and not animate:
        try:
            targets = [sequence_path(output, i, len(frames)) for i in range(len(frames))]
        except (TypeError, ValueError):
            raise UsageError(f"bad frame name pattern '{output}'", code="HW-E-USAGE-PATTERN")
    else:
        targets = [output]

    diag = Diagnostics()
    report = Report("preview")
    report.input = str(source)
    options = ConvertOptions(allow_external=allow_external, limits=limits)
    with report.timed("read"):
        scene = read_scene(source, options, diag)
    try:
        previewer = Previewer(scene, source=source, options=options, diag=diag)
    except HwError as exc:
        raise exc.with_file(str(source))
    progress = _Progress(len(frames))
    images, shots = [], []
    steady = None  # one automatic camera for a whole --times sequence, framing every frame
    try:
        if camera is None and times is not None:
            steady = previewer.camera(frames[0][0], width, height, fov=fov, over=[t for t, _ in frames])
        with report.timed("render"):
            for i, (t, azimuth) in enumerate(frames):
                progress.step(i)
                shot = previewer.shot(t, width, height, samples=samples, name=camera, fov=fov,
                                      azimuth=azimuth, camera=steady)
                shots.append(shot)
                if animate:
                    images.append(shot.result.image)
                else:
                    write_bytes(targets[i], png_bytes(shot.result.image))
            progress.close()
    except HwError as exc:   # a camera the file does not have names the file, as read errors do
        raise exc.with_file(str(source))
    if animate:
        step_ms = (frames[1][0] - frames[0][0]) * 1000.0 if times is not None else 1000.0 / 24.0
        with report.timed("write"):
            write_bytes(output, apng_bytes(images, step_ms))
    report.output = [str(p) for p in targets] if len(targets) > 1 else str(targets[0])
    if as_json:
        roots = [r for r in scene.roots if hasattr(r, "position")]
        report.stats = {"frames": len(shots), "width": width, "height": height, "samples": samples}
        entries = []
        for shot in shots:
            cam = shot.camera.to_json()
            if shot.camera.root < len(roots):
                root = roots[shot.camera.root]
                cam["root_name"] = root.name
                cam["root_position"] = root.position.to_text()
            entries.append({"time": shot.time, "camera": cam, "render_ms": shot.result.stats["render_ms"],
                            "triangles": shot.result.stats["triangles_drawn"]})
        report.extra["camera"] = entries[0]["camera"]
        report.extra["render_ms"] = entries[0]["render_ms"]
        report.extra["frames"] = entries
        emit_json(report.dumps(diag))
    return 0
