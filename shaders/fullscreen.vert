#version 460
// One oversized triangle covering the viewport, generated from gl_VertexIndex (no vertex input).
// No varyings: the tonemapping pass reads its source 1:1 with texelFetch(gl_FragCoord), so the
// interface matches exactly on devices without maintenance4's relaxed matching.

void main() {
    const vec2 uv = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);
    gl_Position = vec4(uv * 2.0 - 1.0, 0.0, 1.0);
}
