// The raw WebGL2 comparison page's script (static/bench/raw-webgl.html).
const P = new URLSearchParams(location.search);
const opt = (k) => P.get(k) === '1';
const canvas = document.getElementById('view');
const gl = canvas.getContext('webgl2', { antialias: false, depth: !opt('fbo'), stencil: false, alpha: !opt('noalpha') });
const probe = Object.assign(document.createElement('canvas'), { width: 1, height: 1 }).getContext('2d', { willReadFrequently: true });
const sync = () => { probe.drawImage(canvas, 256, 256, 1, 1, 0, 0, 1, 1); return probe.getImageData(0, 0, 1, 1).data; };
// sphere 64x32
const S = 64, R = 32, verts = [], idx = [];
const stride = opt('stride48') ? 12 : 3;
for (let r = 0; r <= R; r++) for (let s = 0; s <= S; s++) {
  const th = r / R * Math.PI, ph = s / S * 2 * Math.PI;
  const v = [Math.sin(th) * Math.cos(ph), Math.cos(th), Math.sin(th) * Math.sin(ph)];
  verts.push(...v); for (let k = 3; k < stride; k++) verts.push(0);
}
for (let r = 0; r < R; r++) for (let s = 0; s < S; s++) { const a = r * (S + 1) + s, b = a + S + 1; idx.push(a, b, a + 1, a + 1, b, b + 1); }
const vb = gl.createBuffer(); gl.bindBuffer(gl.ARRAY_BUFFER, vb); gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(verts), gl.STATIC_DRAW);
const u32 = opt('u32');
const ib = gl.createBuffer(); gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ib); gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, u32 ? new Uint32Array(idx) : new Uint16Array(idx), gl.STATIC_DRAW);
const sh = (t, s) => { const o = gl.createShader(t); gl.shaderSource(o, s); gl.compileShader(o); if (!gl.getShaderParameter(o, gl.COMPILE_STATUS)) throw gl.getShaderInfoLog(o); return o; };
const prog = gl.createProgram();
gl.attachShader(prog, sh(gl.VERTEX_SHADER, `#version 300 es
precision highp float; in vec3 p; uniform float flip;
void main(){ vec4 c = vec4(p.x*0.6, p.y*0.6*flip, p.z*0.1+0.5, 1.0); gl_Position = c; }`));
gl.attachShader(prog, sh(gl.FRAGMENT_SHADER, `#version 300 es
precision highp float; out vec4 o; void main(){ o = vec4(1.0); }`));
gl.bindAttribLocation(prog, 0, 'p'); gl.linkProgram(prog); gl.useProgram(prog);
gl.uniform1f(gl.getUniformLocation(prog, 'flip'), opt('fbo') ? -1 : 1);
gl.enableVertexAttribArray(0); gl.vertexAttribPointer(0, 3, gl.FLOAT, false, stride * 4, 0);
if (opt('stride48')) for (let a = 1; a < 4; a++) { gl.enableVertexAttribArray(a); gl.vertexAttribPointer(a, 3, gl.FLOAT, false, 48, 12); }
let fb = null;
if (opt('fbo')) {
  fb = gl.createFramebuffer(); gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
  const tex = gl.createTexture(); gl.bindTexture(gl.TEXTURE_2D, tex); gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA8, 512, 512);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
  const rb = gl.createRenderbuffer(); gl.bindRenderbuffer(gl.RENDERBUFFER, rb);
  gl.renderbufferStorage(gl.RENDERBUFFER, opt('d24') ? gl.DEPTH_COMPONENT24 : gl.DEPTH_COMPONENT32F, 512, 512);
  gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, rb);
}
gl.enable(gl.DEPTH_TEST); gl.depthFunc(gl.LESS); gl.enable(gl.CULL_FACE);
if (opt('stencil')) gl.enable(gl.STENCIL_TEST);
if (opt('scissor')) { gl.enable(gl.SCISSOR_TEST); gl.scissor(0, 0, 512, 512); }
const texs = [0,1,2,3].map(() => { const t = gl.createTexture(); gl.bindTexture(gl.TEXTURE_2D, t); gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA8, 1, 1); return t; });
const smp = gl.createSampler();
const ubo = gl.createBuffer(); gl.bindBuffer(gl.UNIFORM_BUFFER, ubo); gl.bufferData(gl.UNIFORM_BUFFER, 4096, gl.DYNAMIC_DRAW);
function frame() {
  if (opt('ubo')) { gl.bindBuffer(gl.COPY_WRITE_BUFFER, ubo); gl.bufferSubData(gl.COPY_WRITE_BUFFER, 0, new Uint8Array(1504)); gl.bindBufferRange(gl.UNIFORM_BUFFER, 0, ubo, 0, 1504); }
  if (opt('tex')) for (let i = 0; i < 4; i++) { gl.activeTexture(gl.TEXTURE0 + i); gl.bindTexture(gl.TEXTURE_2D, texs[i]); if (!opt('noparam')) { gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_BASE_LEVEL, 0); gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAX_LEVEL, 0); } gl.bindSampler(i, smp); }
  gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
  gl.viewport(0, 0, 512, 512);
  gl.clearColor(0, 0, 0, 1); gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  if (!opt('empty')) { if (opt('inst')) gl.drawElementsInstanced(gl.TRIANGLES, idx.length, u32 ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT, 0, 1); else gl.drawElements(gl.TRIANGLES, idx.length, u32 ? gl.UNSIGNED_INT : gl.UNSIGNED_SHORT, 0); }
  if (opt('invalidate')) gl.invalidateFramebuffer(gl.FRAMEBUFFER, [gl.DEPTH_ATTACHMENT]);
  if (fb) {
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fb); gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, null);
    if (opt('noflip')) gl.blitFramebuffer(0, 0, 512, 512, 0, 0, 512, 512, gl.COLOR_BUFFER_BIT, gl.NEAREST);
    else gl.blitFramebuffer(0, 512, 512, 0, 0, 0, 512, 512, gl.COLOR_BUFFER_BIT, gl.NEAREST);
  }
}
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };
frame(); sync();
const times = [];
for (let i = 0; i < 35; i++) { const t0 = performance.now(); frame(); sync(); if (i >= 5) times.push(performance.now() - t0); await new Promise(r => setTimeout(r, 0)); }
window.benchResult = { frameMs: median(times), min: Math.min(...times) };
