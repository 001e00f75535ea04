"""Mesa llvmpipe through moderngl (EGL, headless): the reference rasterizer of the preview tests.

`gl_render` draws the same triangles with the same camera as `hwtool.preview.render`
and returns colour and window depth, rows top to bottom like hwtool's buffers.
Lighting is computed in the vertex shader from the same light and material
parameters (GL fixed-function equations, written independently in GLSL), so the
shading comparison checks hwtool's lighting and interpolation, not a copy of it.
"""

from __future__ import annotations

import numpy as np

VERTEX_SHADER = """
#version 330
uniform mat4 view;       // world (eye-relative) -> eye
uniform mat4 proj;
uniform vec3 light_dir;  // eye space, direction the light shines
uniform vec3 light_color;
uniform vec3 ambient;
uniform vec3 specular;
uniform float shininess;
uniform int lit;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_color;
out vec3 v_color;
void main() {
    vec4 e = view * vec4(in_pos, 1.0);
    gl_Position = proj * e;
    if (lit == 0) { v_color = in_color; return; }
    vec3 n = normalize(mat3(view) * in_normal);
    vec3 l = normalize(-light_dir);
    vec3 v = normalize(-e.xyz);
    float ndotl = dot(n, l);
    vec3 c = ambient * in_color + max(ndotl, 0.0) * light_color * in_color;
    if (ndotl > 0.0) {
        c += pow(max(dot(n, normalize(l + v)), 0.0), shininess) * light_color * specular;
    }
    v_color = clamp(c, 0.0, 1.0);
}
"""

FRAGMENT_SHADER = """
#version 330
in vec3 v_color;
out vec4 f_color;
void main() { f_color = vec4(v_color, 1.0); }
"""


def available() -> str | None:
    """The GL renderer string when moderngl + EGL + llvmpipe work here, else None."""
    try:
        import moderngl
        ctx = moderngl.create_context(standalone=True, backend="egl")
    except Exception:
        return None
    try:
        return ctx.info.get("GL_RENDERER")
    finally:
        ctx.release()


class GLPeer:
    def __init__(self):
        import moderngl
        self.ctx = moderngl.create_context(standalone=True, backend="egl")
        self.program = self.ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)

    def release(self):
        self.ctx.release()

    def prepared(self, positions, triangles, camera, width, height, *, normals=None, colors=None,
                 light_dir=(0.0, 0.0, -1.0), light_color=(1.0, 1.0, 1.0), ambient=(0.0, 0.0, 0.0),
                 specular=(0.0, 0.0, 0.0), shininess=0.0, lit=False, background=(0.0, 0.0, 0.0)):
        """Upload the triangles and uniforms; returns draw() -> (colour, depth), top row first.

        Calling draw() clears, draws, waits for the GPU (llvmpipe threads) and reads back.
        """
        import moderngl
        ctx = self.ctx
        n = len(positions)
        eye = np.asarray(camera.eye, dtype=np.float64)
        rel = (np.asarray(positions, dtype=np.float64) - eye).astype("f4")
        nrm = np.asarray(normals if normals is not None else np.zeros((n, 3)), dtype="f4")
        col = np.asarray(colors if colors is not None else np.ones((n, 3)), dtype="f4")[:, :3]
        view = np.eye(4)
        view[:3, :3] = camera.basis().T
        program = self.program
        program["view"].write(view.T.astype("f4").tobytes())
        program["proj"].write(camera.gl_projection(width, height).T.astype("f4").tobytes())
        for name, value in (("light_dir", camera.basis().T @ np.asarray(light_dir, float)),
                            ("light_color", light_color), ("ambient", ambient), ("specular", specular)):
            program[name].value = tuple(float(v) for v in value)
        program["shininess"].value = float(shininess)
        program["lit"].value = int(bool(lit))
        vbo = ctx.buffer(np.concatenate([rel, nrm, col], axis=1).astype("f4").tobytes())
        ibo = ctx.buffer(np.ascontiguousarray(triangles, dtype="i4").tobytes())
        vao = ctx.vertex_array(program, [(vbo, "3f 3f 3f", "in_pos", "in_normal", "in_color")],
                               index_buffer=ibo, index_element_size=4)
        fbo = ctx.framebuffer(color_attachments=[ctx.texture((width, height), 4, dtype="f4")],
                              depth_attachment=ctx.depth_texture((width, height)))
        self._objects = [vao, ibo, vbo, fbo]

        def draw():
            fbo.use()
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
            fbo.clear(*background, 1.0, depth=1.0)
            vao.render(moderngl.TRIANGLES)
            ctx.finish()
            color = np.frombuffer(fbo.read(components=3, dtype="f4"), dtype="f4").reshape(height, width, 3)
            depth = np.frombuffer(fbo.read(components=1, attachment=-1, dtype="f4"), dtype="f4")
            return color[::-1].copy(), depth.reshape(height, width)[::-1].copy()
        return draw

    def render(self, positions, triangles, camera, width, height, **kwargs):
        """(colour (H, W, 3) float, depth (H, W) float) of the triangles, top row first."""
        draw = self.prepared(positions, triangles, camera, width, height, **kwargs)
        try:
            return draw()
        finally:
            for obj in self._objects:
                obj.release()
