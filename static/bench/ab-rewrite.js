// Named rewrites of the GLSL that naga writes for the built-in shader's fragment stage, applied
// at shaderSource (WebGL2 only) to whichever renderer is being created while
// `window.abRewrites` names them. An experiment tool for the A/B page (static/bench/ab.js),
// not the renderer: each rewrite states what it removes, and a rewrite whose text is no longer
// in naga's output throws (so a stale one fails rather than measuring nothing).
(() => {
  const rewrites = {
    // No face normal: the derivatives of the position and the face normal become unused (the
    // interpolated normal's fallback is the view vector instead).
    'no-face': [
      ['vec3 world_dx = dFdx(in_1.world);', 'vec3 world_dx = vec3(0.0);'],
      ['vec3 world_dy = dFdy(in_1.world);', 'vec3 world_dy = vec3(0.0);'],
      ['vec3 _e53 = safe_normalize(cross(world_dx, world_dy), _e20);', 'vec3 _e53 = _e20;'],
    ],
    // Plain normalize, no guard and no fallback (so the face normal is unused too).
    'plain-normalize': [
      [/vec3 safe_normalize\(vec3 v, vec3 fallback\) \{[^}]*\}/, 'vec3 safe_normalize(vec3 v, vec3 fallback) {\n    return normalize(v);\n}'],
    ],
    // No attenuation factor (the bench scene's is 1).
    'no-attenuation': [
      [/float (_e\d+) = attenuation_factor\(light\.attenuation\.xyz, d_1\);/, 'float $1 = 1.0;'],
    ],
    // The sRGB encode's pow replaced by a sqrt (not the contract's curve: a cost, not a result).
    'srgb-sqrt': [['pow(c, vec3(0.41666666))', 'sqrt(c)']],
  };
  const wrapped = WebGL2RenderingContext.prototype.shaderSource;
  WebGL2RenderingContext.prototype.shaderSource = function (shader, source) {
    const names = window.abRewrites || [];
    if (names.length && source.includes('_fs2p_location0') && source.includes('vec4 shade(')) {
      for (const name of names) {
        const steps = rewrites[name];
        if (!steps) throw new Error(`ab-rewrite: no rewrite named ${name} (${Object.keys(rewrites).join(', ')})`);
        for (const [from, to] of steps) {
          const next = source.replace(from, to);
          if (next === source) throw new Error(`ab-rewrite ${name}: ${from} is not in naga's GLSL any more`);
          source = next;
        }
      }
      (window.abRewritten ||= []).push(names.join('+'));
    }
    return wrapped.call(this, shader, source);
  };
  window.abRewriteNames = Object.keys(rewrites);
})();
