// A small WebGL viewer: meshes with per-vertex sRGB colours, two-sided Lambert light, orbit with the mouse
// (drag), zoom (wheel). Meshes come from the studio's mesh JSON: flat positions (cm), triangles, colours.
"use strict";

class Viewer {
  constructor(canvas) {
    this.canvas = canvas;
    const opts = { preserveDrawingBuffer: true, antialias: true };
    const gl = canvas.getContext("webgl2", opts) || canvas.getContext("webgl", opts);
    if (!gl) throw new Error("this browser has no WebGL");
    this.gl = gl;
    this.uint32 = typeof WebGL2RenderingContext !== "undefined" && gl instanceof WebGL2RenderingContext
      || !!gl.getExtension("OES_element_index_uint");
    this.meshes = [];
    this.yaw = 0; this.pitch = 0.15; this.distance = 300; this.centre = [0, 0, 0];
    this.program = this.makeProgram();
    let drag = null;
    canvas.addEventListener("mousedown", (e) => { drag = [e.clientX, e.clientY]; });
    window.addEventListener("mouseup", () => { drag = null; });
    window.addEventListener("mousemove", (e) => {
      if (!drag) return;
      this.yaw += (e.clientX - drag[0]) * 0.01;
      this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      this.draw();
    });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.distance = Math.max(20, Math.min(2000, this.distance * Math.exp(e.deltaY * 0.001)));
      this.draw();
    }, { passive: false });
  }

  makeProgram() {
    const gl = this.gl;
    const vs = `attribute vec3 p; attribute vec3 n; attribute vec3 c; uniform mat4 m; varying vec3 vc; varying vec3 vn;
      void main() { gl_Position = m * vec4(p, 1.0); vc = c; vn = n; }`;
    const fs = `precision mediump float; varying vec3 vc; varying vec3 vn; uniform vec3 eye;
      void main() { vec3 n = normalize(vn); float l = 0.35 + 0.65 * abs(dot(n, normalize(eye)));
        gl_FragColor = vec4(vc * l, 1.0); }`;
    const compile = (type, src) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    const prog = gl.createProgram();
    gl.attachShader(prog, compile(gl.VERTEX_SHADER, vs));
    gl.attachShader(prog, compile(gl.FRAGMENT_SHADER, fs));
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog));
    return prog;
  }

  // meshes: [{name, positions, triangles, colours, visible}]
  setMeshes(meshes) {
    const gl = this.gl;
    for (const m of this.meshes) for (const b of m.buffers) gl.deleteBuffer(b);
    this.meshes = meshes.map((m) => this.upload(m));
    this.fit();
    this.draw();
  }

  upload(m) {
    const gl = this.gl;
    const p = new Float32Array(m.positions);
    const t = this.uint32 ? new Uint32Array(m.triangles) : new Uint16Array(m.triangles);
    const n = new Float32Array(p.length);
    for (let i = 0; i < t.length; i += 3) {
      const a = 3 * t[i], b = 3 * t[i + 1], c = 3 * t[i + 2];
      const ux = p[b] - p[a], uy = p[b + 1] - p[a + 1], uz = p[b + 2] - p[a + 2];
      const vx = p[c] - p[a], vy = p[c + 1] - p[a + 1], vz = p[c + 2] - p[a + 2];
      const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      for (const k of [a, b, c]) { n[k] += nx; n[k + 1] += ny; n[k + 2] += nz; }
    }
    const col = new Float32Array(m.colours.length);
    for (let i = 0; i < col.length; i++) col[i] = m.colours[i] / 255;
    const buf = (target, data) => { const b = gl.createBuffer(); gl.bindBuffer(target, b); gl.bufferData(target, data, gl.STATIC_DRAW); return b; };
    const buffers = [buf(gl.ARRAY_BUFFER, p), buf(gl.ARRAY_BUFFER, n), buf(gl.ARRAY_BUFFER, col), buf(gl.ELEMENT_ARRAY_BUFFER, t)];
    return { name: m.name, visible: m.visible !== false, buffers, count: t.length, positions: p, colours: col };
  }

  // Paint the given vertices of a mesh magenta (an empty list restores its colours).
  highlight(name, vertices) {
    const gl = this.gl;
    for (const m of this.meshes) {
      if (m.name !== name) continue;
      const col = m.colours.slice();
      for (const v of vertices) { col[3 * v] = 1; col[3 * v + 1] = 0; col[3 * v + 2] = 1; }
      gl.bindBuffer(gl.ARRAY_BUFFER, m.buffers[2]);
      gl.bufferData(gl.ARRAY_BUFFER, col, gl.STATIC_DRAW);
    }
    this.draw();
  }

  setVisible(name, visible) {
    for (const m of this.meshes) if (m.name === name) m.visible = visible;
    this.draw();
  }

  fit() {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (const m of this.meshes) {
      for (let i = 0; i < m.positions.length; i += 3) {
        for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], m.positions[i + k]); hi[k] = Math.max(hi[k], m.positions[i + k]); }
      }
    }
    if (lo[0] === Infinity) return;
    this.centre = [0, 1, 2].map((k) => (lo[k] + hi[k]) / 2);
    const size = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
    this.distance = size * 1.6;
  }

  matrix() {
    const w = this.canvas.width, h = this.canvas.height;
    const cy = Math.cos(this.yaw), sy = Math.sin(this.yaw), cp = Math.cos(this.pitch), sp = Math.sin(this.pitch);
    const eye = [this.centre[0] + this.distance * sy * cp, this.centre[1] + this.distance * sp, this.centre[2] + this.distance * cy * cp];
    const f = [0, 1, 2].map((k) => this.centre[k] - eye[k]);
    const norm = (v) => { const l = Math.hypot(v[0], v[1], v[2]); return v.map((x) => x / l); };
    const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    const fz = norm(f), s = norm(cross(fz, [0, 1, 0])), u = cross(s, fz);
    const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const view = [s[0], u[0], -fz[0], 0, s[1], u[1], -fz[1], 0, s[2], u[2], -fz[2], 0, -dot(s, eye), -dot(u, eye), dot(fz, eye), 1];
    const near = this.distance * 0.05, far = this.distance * 10, t = 1 / Math.tan(0.35);
    const proj = [t * h / w, 0, 0, 0, 0, t, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, 2 * far * near / (near - far), 0];
    const out = new Float32Array(16);
    for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) {
      let x = 0;
      for (let k = 0; k < 4; k++) x += proj[k * 4 + r] * view[c * 4 + k];
      out[c * 4 + r] = x;
    }
    return { m: out, eye: [eye[0] - this.centre[0], eye[1] - this.centre[1], eye[2] - this.centre[2]] };
  }

  draw() {
    const gl = this.gl, c = this.canvas;
    c.width = c.clientWidth || 640; c.height = c.clientHeight || 420;
    gl.viewport(0, 0, c.width, c.height);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.useProgram(this.program);
    const { m, eye } = this.matrix();
    gl.uniformMatrix4fv(gl.getUniformLocation(this.program, "m"), false, m);
    gl.uniform3fv(gl.getUniformLocation(this.program, "eye"), eye);
    for (const mesh of this.meshes) {
      if (!mesh.visible) continue;
      ["p", "n", "c"].forEach((name, i) => {
        const loc = gl.getAttribLocation(this.program, name);
        gl.bindBuffer(gl.ARRAY_BUFFER, mesh.buffers[i]);
        gl.enableVertexAttribArray(loc);
        gl.vertexAttribPointer(loc, 3, gl.FLOAT, false, 0, 0);
      });
      gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, mesh.buffers[3]);
      gl.drawElements(gl.TRIANGLES, mesh.count, this.uint32 ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT, 0);
    }
  }
}
window.Viewer = Viewer;
