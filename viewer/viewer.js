// radpano's headset viewer (issue 17). The over-under panorama (left eye on top) on a
// sphere round the viewer, one half per eye; the simulated luminance under a reticle from
// the linear picture; false colour; the stages A–E beside the device mapping T; with the
// manifest's "lighting" (issue 31), the luminaire groups' linear pictures composed on the GPU
// under dimmer and CCT controls, on screen and in the headset, every change logged; with
// the manifest's "glare", the glare study's DGP and Ev for where one looks and its glare
// sources outlined in false colour.
//
// Conventions (docs/DESIGN.md §D): column c faces azimuth 2π((W−1)/2 − c)/W from the
// image centre, which is the panorama's forward direction; each half spans altitude
// +90° (top row) to −90°. three.js is Y up with −Z forward, so a direction d maps to
// azimuth atan2(−d.x, −d.z) and altitude asin(d.y): forward is in front when a WebXR
// session starts (its 'local' space faces −Z).
import * as THREE from 'three';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);

// ------------------------------------------------------------------ Radiance pictures
/** Read a Radiance RGBE picture (flat, new-style or old-style run length): its size,
 *  EXPOSURE product and its pixels as RGBE bytes, top row first (4 bytes a pixel: the
 *  page keeps these, a quarter of float RGBA, and decodes on demand). */
export function readRGBE(buffer) {
  const bytes = new Uint8Array(buffer);
  let pos = 0;
  const line = () => {
    let s = '';
    while (pos < bytes.length && bytes[pos] !== 10) s += String.fromCharCode(bytes[pos++]);
    pos++;
    return s;
  };
  if (!line().startsWith('#?')) throw new Error('not a Radiance picture');
  let exposure = 1;
  for (let s = line(); s !== ''; s = line()) {
    if (pos >= bytes.length) throw new Error('picture header has no end');
    const m = s.match(/^\s*EXPOSURE\s*=\s*([-+0-9.eE]+)/);
    if (m) exposure *= parseFloat(m[1]);
    if (s.startsWith('FORMAT=') && !s.includes('32-bit_rle_rgbe')) throw new Error(`unsupported ${s}`);
  }
  const res = line().trim().match(/^-Y\s+(\d+)\s+\+X\s+(\d+)$/);
  if (!res) throw new Error('unsupported picture orientation (want -Y H +X W)');
  const h = +res[1], w = +res[2];
  const rgbe = new Uint8Array(w * h * 4);
  for (let y = 0; y < h; y++) {
    const row = rgbe.subarray(4 * w * y, 4 * w * (y + 1));
    if (w >= 8 && w < 32768 && bytes[pos] === 2 && bytes[pos + 1] === 2 && !(bytes[pos + 2] & 128)) {
      if (((bytes[pos + 2] << 8) | bytes[pos + 3]) !== w) throw new Error('bad scanline width');
      pos += 4;
      for (let c = 0; c < 4; c++) {
        for (let x = 0; x < w;) {
          let n = bytes[pos++];
          if (n > 128) {
            n -= 128;
            const v = bytes[pos++];
            for (; n > 0; n--) row[4 * x++ + c] = v;
          } else {
            for (; n > 0; n--) row[4 * x++ + c] = bytes[pos++];
          }
        }
      }
    } else {
      let shift = 0;
      for (let x = 0; x < w;) {
        const p = bytes.subarray(pos, pos + 4);
        pos += 4;
        if (p[0] === 1 && p[1] === 1 && p[2] === 1 && x > 0) {    // old-style run
          const n = p[3] << shift;
          for (let k = 0; k < n; k++, x++) row.copyWithin(4 * x, 4 * (x - 1), 4 * x);
          shift += 8;
        } else {
          row.set(p, 4 * x++);
          shift = 0;
        }
      }
    }
    if (pos > bytes.length) throw new Error('picture is truncated');
  }
  return { width: w, height: h, exposure, rgbe };
}

/** One pixel's RGB as Radiance decodes it: (m + ½)·2^(e−136), 0 when e = 0. */
export function pixelRGB(pic, col, row) {
  const o = 4 * (row * pic.width + col), b = pic.rgbe, e = b[o + 3];
  if (!e) return [0, 0, 0];
  const f = Math.pow(2, e - 136);
  return [(b[o] + 0.5) * f, (b[o + 1] + 0.5) * f, (b[o + 2] + 0.5) * f];
}

// ------------------------------------------------------------------ textures in tiles
/** How one eye's half (W x H/2 pixels) is cut into textures no side of which exceeds
 *  maxSide: an nx x ny grid of pixel ranges, each texture one pixel larger on every side
 *  (its neighbours' pixels, across the 360° seam by wrapping, at the poles by repeating
 *  the edge row) so that bilinear filtering at a tile's edge reads what one texture would. */
export function tileGrid(width, half, maxSide) {
  const inner = maxSide - 2;
  if (!(inner >= 1)) throw new Error(`texture limit ${maxSide} is too small`);
  const nx = Math.ceil(width / inner), ny = Math.ceil(half / inner);
  const cuts = (n, len) => Array.from({ length: n + 1 }, (_, i) => Math.round(i * len / n));
  const xs = cuts(nx, width), ys = cuts(ny, half), tiles = [];
  for (let j = 0; j < ny; j++) {
    for (let i = 0; i < nx; i++) tiles.push({ x0: xs[i], x1: xs[i + 1], y0: ys[j], y1: ys[j + 1] });
  }
  return { nx, ny, tiles };
}

/** One tile of one eye as texels: `put(out, o, col, row)` writes the picture's pixel
 *  (col, row of the whole over-under picture) at out[o..o+3]; the border as tileGrid says. */
function tileTexels(ArrayType, width, half, eye, tile, put) {
  const tw = tile.x1 - tile.x0 + 2, th = tile.y1 - tile.y0 + 2, out = new ArrayType(4 * tw * th);
  for (let r = 0; r < th; r++) {
    const row = eye * half + Math.min(half - 1, Math.max(0, tile.y0 - 1 + r));
    for (let c = 0; c < tw; c++) {
      const col = ((tile.x0 - 1 + c) % width + width) % width;
      put(out, 4 * (r * tw + c), col, row);
    }
  }
  return { data: out, tw, th };
}

/** A linear picture's tile as float RGBA (Radiance's decoding, (m + ½)·2^(e−136)). */
function floatTile(pic, eye, tile) {
  const scale = new Float32Array(256), b = pic.rgbe, w = pic.width;
  for (let e = 1; e < 256; e++) scale[e] = Math.pow(2, e - 136);
  return tileTexels(Float32Array, w, pic.height / 2, eye, tile, (out, o, col, row) => {
    const i = 4 * (row * w + col), f = scale[b[i + 3]];
    out[o] = f ? (b[i] + 0.5) * f : 0;
    out[o + 1] = f ? (b[i + 1] + 0.5) * f : 0;
    out[o + 2] = f ? (b[i + 2] + 0.5) * f : 0;
    out[o + 3] = 1;
  });
}

/** A linear picture's tile as its RGBE bytes (the lighting groups: a quarter of float
 *  RGBA, decoded in the shader from exact texels, never filtered as bytes). */
function rgbeTile(pic, eye, tile) {
  const b = pic.rgbe, w = pic.width;
  return tileTexels(Uint8Array, w, pic.height / 2, eye, tile, (out, o, col, row) => {
    const i = 4 * (row * w + col);
    out[o] = b[i]; out[o + 1] = b[i + 1]; out[o + 2] = b[i + 2]; out[o + 3] = b[i + 3];
  });
}

/** A device picture's (8-bit RGBA, the whole picture) tile, its bytes as they are. */
function byteTile(bytes, width, height, eye, tile) {
  return tileTexels(Uint8Array, width, height / 2, eye, tile, (out, o, col, row) => {
    const i = 4 * (row * width + col);
    out[o] = bytes[i]; out[o + 1] = bytes[i + 1]; out[o + 2] = bytes[i + 2]; out[o + 3] = 255;
  });
}

// ------------------------------------------------------------------ geometry
/** The picture's pixel (column, row) that direction d (three.js, Y up) falls in, in
 *  the half of the given eye (0 left = top, 1 right = bottom). */
export function pixelOf(d, width, height, eye) {
  const n = Math.hypot(d.x, d.y, d.z);
  const az = Math.atan2(-d.x, -d.z);
  const alt = Math.asin(Math.max(-1, Math.min(1, d.y / n)));
  let u = 0.5 - az / (2 * Math.PI);
  u -= Math.floor(u);
  const v = 0.5 - alt / Math.PI;
  const half = height / 2;
  const col = Math.min(width - 1, Math.floor(u * width));
  const row = Math.min(half - 1, Math.floor(v * half)) + eye * half;
  return { col, row, az: az * 180 / Math.PI, alt: alt * 180 / Math.PI };
}

/** The false-colour ramp (blue, cyan, green, yellow, red) at t in 0..1; the shader's too. */
function ramp(t) {
  t = Math.max(0, Math.min(1, t));
  const c = (k) => Math.max(0, Math.min(1, 1.5 - Math.abs(4 * t - k)));
  return [c(3), c(2), c(1)];
}

const VERT = `
varying vec3 vDir;
void main() {
  vDir = position;
  gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
}`;
/** The fragment shader, for `ng` lighting groups (0: none). Lighting: each group's tile
 *  holds RGBE bytes; the shader fetches the four texels round the sample point
 *  (texelFetch: no filtering of the bytes), decodes each as Radiance does, weights each
 *  group's by gain[g] (dim · rgb / nominal_rgb · 179 / EXPOSURE: cd/m²) and adds them,
 *  then filters bilinearly (the sum is linear, so this is the filtered composition).
 *  `probe` (with PROBE_VERT): the composition of one texel, raw, for the probe's read-back. */
function makeFrag(ng) {
  const sum = Array.from({ length: ng }, (_, g) => `  c += gain[${g}] * rgbeTexel(groups[${g}], t);`).join('\n');
  return `
precision highp float;
uniform sampler2D map;        // the stage shown, this patch's tile: device bytes or linear radiance
uniform sampler2D lumMap;     // the linear picture false colour reads, the same tile
uniform vec4 tile;            // the tile's first texel as a pixel of its eye (x, y), its texels (w, h)
uniform vec2 eyeSize;         // one eye's half: W x H/2 pixels
uniform bool linearMap;
uniform bool falseColour;
uniform bool lighting;        // compose the groups (scale: the mapping's k · 2^EV)
uniform bool probe;           // output the composition of texel probeTexel, raw cd/m²
uniform ivec2 probeTexel;
uniform float scale;          // linear: exposure k · 179 / EXPOSURE · 2^EV
uniform float lumScale;       // lumMap: 179 / EXPOSURE
uniform float gammaInv;
uniform float logMin, logMax;
${ng ? `uniform sampler2D groups[${ng}];\nuniform vec3 gain[${ng}];` : ''}
varying vec3 vDir;
const float PI = 3.141592653589793;
const vec3 LUMW = vec3(0.265105820, 0.670105820, 0.064788360);
vec3 ramp(float t) {
  t = clamp(t, 0.0, 1.0);
  return clamp(vec3(1.5 - abs(4.0 * t - 3.0), 1.5 - abs(4.0 * t - 2.0), 1.5 - abs(4.0 * t - 1.0)), 0.0, 1.0);
}
vec3 rgbeTexel(sampler2D s, ivec2 t) {
  vec4 b = floor(texelFetch(s, t, 0) * 255.0 + 0.5);
  return b.a > 0.0 ? (b.rgb + 0.5) * exp2(b.a - 136.0) : vec3(0.0);
}
vec3 composeTexel(ivec2 t) {
  vec3 c = vec3(0.0);
${sum}
  return c;
}
// p: the sample point in the tile's texels (texel i spans i .. i + 1)
vec3 composeAt(vec2 p) {
  vec2 q = p - 0.5, f = fract(q);
  ivec2 hi = ivec2(tile.zw) - 1;
  ivec2 a = clamp(ivec2(floor(q)), ivec2(0), hi), b = clamp(ivec2(floor(q)) + 1, ivec2(0), hi);
  return mix(mix(composeTexel(a), composeTexel(ivec2(b.x, a.y)), f.x),
             mix(composeTexel(ivec2(a.x, b.y)), composeTexel(b), f.x), f.y);
}
void main() {
  if (probe) {
    gl_FragColor = vec4(composeTexel(probeTexel), 1.0);
    return;
  }
  vec3 d = normalize(vDir);
  float az = atan(-d.x, -d.z);
  float alt = asin(clamp(d.y, -1.0, 1.0));
  // the direction's place in its eye's half, in pixels, brought within half a turn of
  // the tile (the seam), then in the tile's texels
  vec2 g = vec2((0.5 - az / (2.0 * PI)) * eyeSize.x, (0.5 - alt / PI) * eyeSize.y);
  float cx = tile.x + 0.5 * tile.z;
  g.x -= eyeSize.x * floor((g.x - cx) / eyeSize.x + 0.5);
  vec2 uv = (g - tile.xy) / tile.zw;
  vec3 c;
  if (lighting) {
    vec3 L = composeAt(g - tile.xy);                      // cd/m² per channel
    c = falseColour ? ramp((log(max(dot(L, LUMW), 1e-9)) / log(10.0) - logMin) / (logMax - logMin))
                    : pow(clamp(L * scale, 0.0, 1.0), vec3(gammaInv));
  } else if (falseColour) {
    float L = dot(texture2D(lumMap, uv).rgb, LUMW) * lumScale;
    c = ramp((log(max(L, 1e-9)) / log(10.0) - logMin) / (logMax - logMin));
  } else if (linearMap) {
    c = pow(clamp(texture2D(map, uv).rgb * scale, 0.0, 1.0), vec3(gammaInv));
  } else {
    c = texture2D(map, uv).rgb;
  }
  gl_FragColor = vec4(c, 1.0);
}`;
}
// the probe's read-back: one fragment, the whole (1 x 1) target
const PROBE_VERT = `
varying vec3 vDir;
void main() { vDir = vec3(0.0, 0.0, -1.0); gl_Position = vec4(position.xy, 0.0, 1.0); }`;

// ------------------------------------------------------------------ the viewer
const manifestResponse = await fetch('./viewer.json');
const manifest = await manifestResponse.json();
const W = manifest.weights = manifest.luminance.weights;
const LIGHT = manifest.lighting || null;     // issue 31: luminaire groups composed here
const NG = LIGHT ? LIGHT.groups.length : 0;
const GLARE_FILE = manifest.glare || null;   // the glare study's table (glare.json), if any
const state = {
  stage: params.get('stage') || manifest.default, eye: 0, sbs: false, fc: false, ev: 0,
  yaw: 0, pitch: 0, pointer: null, loaded: {}, errors: [],
};
window.radpano = { state, manifest, ready: false, pixelOf, readAt: null };

// ------------------------------------------------------------------ the lighting log
// Every change of the lighting (on screen or in the headset) as one JSON line on the
// console, and POSTed to ./log where the server says it takes them (bin/serve --log puts
// its header on every answer); the first failed POST stops the posting.
const LOG_PREFIX = 'radpano-log ';
const logSink = { post: manifestResponse.headers.has('X-Radpano-Log'), sent: 0, failed: 0 };
window.radpano.logSink = logSink;
function logEvent(source, event, i = null) {
  if (!LIGHT || LIGHT.log === false) return;
  const g = i === null ? null : state.light.groups[i];
  const rec = {
    t_iso: new Date().toISOString(), t_ms: performance.now(), source, event,
    group: g ? LIGHT.groups[i].name : null, dim: g ? g.dim : null, cct_k: g ? g.cct_k : null,
    preset: state.light.preset === null ? 'custom' : state.light.preset,
  };
  console.log(LOG_PREFIX + JSON.stringify(rec));
  if (!logSink.post) return;
  logSink.sent++;
  fetch('log', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(rec) })
    .then((r) => { if (!r.ok) { logSink.post = false; logSink.failed++; } })
    .catch(() => { logSink.post = false; logSink.failed++; });
}

const canvas = $('view');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
renderer.outputColorSpace = THREE.LinearSRGBColorSpace;   // the shader writes display values
renderer.setPixelRatio(Math.min(2, window.devicePixelRatio));
renderer.xr.enabled = true;
renderer.xr.setReferenceSpaceType('local');

const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(75, 1, 0.05, 200);
camera.rotation.order = 'YXZ';
const fcLog = [Math.log10(manifest.false_colour.min_cd_m2), Math.log10(manifest.false_colour.max_cd_m2)];

// Each eye's sphere is one patch per texture tile (tileGrid: the GPU's texture limit, or
// ?maxtex=N), each patch half a pixel wider than its tile all round so none leaves a crack.
if (NG > 14) throw new Error(`${NG} lighting groups: the page composes at most 14`);
const FRAG_SRC = makeFrag(NG);
// each group's factor per channel (cd/m² from the stored value), shared by every patch
const gainVecs = Array.from({ length: NG }, () => new THREE.Vector3());
function lightingUniforms() {
  return {
    lighting: { value: false }, probe: { value: false }, probeTexel: { value: new THREE.Vector2() },
    ...(NG ? { groups: { value: new Array(NG).fill(null) }, gain: { value: gainVecs } } : {}),
  };
}
const maxTexture = Math.min(renderer.capabilities.maxTextureSize, Number(params.get('maxtex')) || Infinity);
const grid = tileGrid(manifest.width, manifest.height / 2, maxTexture);
const eyeSize = new THREE.Vector2(manifest.width, manifest.height / 2);
const patches = [];
function patch(eye, k) {
  const tl = grid.tiles[k], W_ = manifest.width, half = manifest.height / 2;
  const u0 = (tl.x0 - 0.5) / W_, u1 = (tl.x1 + 0.5) / W_;
  const v0 = Math.max(0, (tl.y0 - 0.5) / half), v1 = Math.min(1, (tl.y1 + 0.5) / half);
  const mat = new THREE.ShaderMaterial({
    vertexShader: VERT, fragmentShader: FRAG_SRC, side: THREE.BackSide, depthWrite: false,
    uniforms: {
      map: { value: null }, lumMap: { value: null },
      tile: { value: new THREE.Vector4(tl.x0 - 1, tl.y0 - 1, tl.x1 - tl.x0 + 2, tl.y1 - tl.y0 + 2) },
      eyeSize: { value: eyeSize },
      linearMap: { value: false }, falseColour: { value: false }, scale: { value: 1 },
      lumScale: { value: 179 }, gammaInv: { value: 1 / manifest.gamma },
      logMin: { value: fcLog[0] }, logMax: { value: fcLog[1] },
      ...lightingUniforms(),
    },
  });
  // three's sphere: azimuth atan2(-x, -z) = phi + 90°, so u = 1/4 - phi / 2π; v = theta / π
  const geo = new THREE.SphereGeometry(50, Math.max(2, Math.ceil(96 * (u1 - u0))),
    Math.max(2, Math.ceil(48 * (v1 - v0))), 2 * Math.PI * (0.25 - u1), 2 * Math.PI * (u1 - u0),
    Math.PI * v0, Math.PI * (v1 - v0));
  const mesh = new THREE.Mesh(geo, mat);
  mesh.layers.set(eye + 1);       // three's XR cameras: layer 1 left eye, 2 right eye
  mesh.renderOrder = -1;
  mesh.userData = { eye, k };
  patches.push(mesh);
  return mesh;
}
function sphereFor(eye) {
  const group = new THREE.Group();
  grid.tiles.forEach((_, k) => group.add(patch(eye, k)));
  scene.add(group);
  return group;
}
const spheres = [sphereFor(0), sphereFor(1)];
window.radpano.tiles = { limit: maxTexture, nx: grid.nx, ny: grid.ny };

/** A tile's texture (flipY off: row 0, the top, at v = 0 as the shader samples). */
function tileTexture({ data, tw, th }, type, rgbe = false) {
  const tex = new THREE.DataTexture(data, tw, th, THREE.RGBAFormat, type);
  if (rgbe) {                          // RGBE bytes: fetched texel by texel, never filtered
    tex.colorSpace = THREE.NoColorSpace;
    tex.onUpdate = () => { tex.image = { data: null, width: tw, height: th }; };
  } else if (type === THREE.FloatType) {
    tex.internalFormat = 'RGBA16F';   // half floats on the GPU: filterable everywhere, half the memory
    tex.onUpdate = () => { tex.image = { data: null, width: tw, height: th }; };   // let go once uploaded
  } else {
    tex.colorSpace = THREE.NoColorSpace;
  }
  tex.flipY = false;
  tex.generateMipmaps = false;
  tex.minFilter = tex.magFilter = rgbe ? THREE.NearestFilter : THREE.LinearFilter;
  tex.wrapS = tex.wrapT = THREE.ClampToEdgeWrapping;   // the tiles' borders hold the seam
  tex.needsUpdate = true;
  return tex;
}

/** The 8-bit pixels of a decoded picture, as they are in the file. */
function bitmapBytes(bitmap) {
  const c = new OffscreenCanvas(bitmap.width, bitmap.height);
  const g = c.getContext('2d', { willReadFrequently: true });
  g.drawImage(bitmap, 0, 0);
  return g.getImageData(0, 0, bitmap.width, bitmap.height).data;
}

/** The lighting groups' pictures: decoded bytes kept for the probe, each eye's tiles
 *  one RGBE texture per group (tex[eye][tile][group]). */
async function loadLighting() {
  const pics = await Promise.all(LIGHT.groups.map(async (g) => {
    const pic = readRGBE(await (await fetch(g.file)).arrayBuffer());
    if (pic.width !== manifest.width || pic.height !== manifest.height) {
      throw new Error(`group ${g.name} is ${pic.width}x${pic.height}, the panorama ${manifest.width}x${manifest.height}`);
    }
    pic.exposure = g.exposure;           // the manifest's (getinfo's product)
    return pic;
  }));
  const tex = [0, 1].map((eye) => grid.tiles.map((tl) =>
    pics.map((pic) => tileTexture(rgbeTile(pic, eye, tl), THREE.UnsignedByteType, true))));
  state.loaded.lighting = { entry: { name: 'lighting', kind: 'lighting' }, tex, pics };
  return state.loaded.lighting;
}

async function loadStage(name) {
  if (state.loaded[name]) return state.loaded[name];
  if (name === 'lighting' && LIGHT) return loadLighting();
  const entry = manifest.stages.find((s) => s.name === name);
  if (!entry) throw new Error(`no stage ${name}`);
  let tex, pic = null, bitmap = null;
  if (entry.kind === 'device') {
    const blob = await (await fetch(entry.file)).blob();
    bitmap = await createImageBitmap(blob, { imageOrientation: 'none', colorSpaceConversion: 'none', premultiplyAlpha: 'none' });
    const bytes = bitmapBytes(bitmap);
    tex = [0, 1].map((eye) => grid.tiles.map((tl) =>
      tileTexture(byteTile(bytes, bitmap.width, bitmap.height, eye, tl), THREE.UnsignedByteType)));
  } else {
    const buf = await (await fetch(entry.file)).arrayBuffer();
    pic = readRGBE(buf);
    pic.exposure = entry.exposure;       // the manifest's (getinfo's product)
    // the luminance reading decodes pic.rgbe itself; the tiles are float copies let go once uploaded
    tex = [0, 1].map((eye) => grid.tiles.map((tl) => tileTexture(floatTile(pic, eye, tl), THREE.FloatType)));
  }
  state.loaded[name] = { entry, tex, pic, bitmap };
  return state.loaded[name];
}

/** Let go of the stages neither shown nor read (a paper-size stage is ~270 MB of GPU
 *  memory): T, the picture T maps, the stage shown and the picture it reads stay (a sky
 *  sweep's "<sky> T" reads its own sky's). */
function release() {
  const keep = new Set([manifest.default, linearOf(manifest.default), state.stage,
    linearOf(state.stage)]);
  for (const name of Object.keys(state.loaded)) {
    if (keep.has(name)) continue;
    for (const tx of state.loaded[name].tex.flat(2)) tx.dispose();
    delete state.loaded[name];
  }
}

/** The linear picture luminance is read from for the stage shown (T: the one it maps). */
function linearOf(name) {
  if (name === 'lighting') return name;
  const entry = manifest.stages.find((s) => s.name === name);
  return entry.kind === 'device' ? entry.linear : name;
}

function applyUniforms() {
  const shown = state.loaded[state.stage], lum = state.loaded[linearOf(state.stage)];
  const composing = shown.entry.kind === 'lighting';
  if (LIGHT) updateGains();
  for (const s of patches) {
    const u = s.material.uniforms, { eye, k } = s.userData;
    u.lighting.value = composing;
    if (composing) {
      u.groups.value = shown.tex[eye][k];
      u.map.value = u.lumMap.value = null;
      u.scale.value = mapping().k * Math.pow(2, state.ev);
      u.falseColour.value = state.fc;
      continue;
    }
    u.map.value = shown.tex[eye][k];
    u.linearMap.value = shown.entry.kind === 'linear';
    u.scale.value = manifest.exposure * 179 / (shown.entry.exposure || 1) * Math.pow(2, state.ev);
    u.lumMap.value = state.fc ? lum.tex[eye][k] : shown.tex[eye][k];   // bound (and uploaded) when used
    u.lumScale.value = 179 / lum.entry.exposure;
    u.falseColour.value = state.fc;
  }
  $('ev').textContent = `${state.ev > 0 ? '+' : ''}${state.ev} EV`;
  $('fc').classList.toggle('on', state.fc);
  for (const b of $('stages').children) b.classList.toggle('on', b.dataset.stage === state.stage);
  $('legend').style.display = state.fc ? 'block' : 'none';
  if (LIGHT) updateLightingPanel();
  updateLayer();
}

async function showStage(name) {
  $('status').textContent = `loading ${name}…`;
  await loadStage(name);
  await loadStage(linearOf(name));
  state.stage = name;
  applyUniforms();
  release();
  $('status').textContent = name === 'lighting'
    ? `${manifest.title} · lighting (stage ${LIGHT.stage}'s groups)` : `${manifest.title} · ${stageLabel(name)}`;
  readout();
}

/** "stage E", or with a sky sweep "sky <name> · stage E" (a sky's own entries are named
 *  "<sky> T", "<sky> E"; the others are the first sky's). */
function stageLabel(name) {
  const entry = manifest.stages.find((s) => s.name === name);
  if (!manifest.skies) return `stage ${name}`;
  const sky = entry.sky || manifest.skies[0];
  return `sky ${sky} · stage ${entry.sky ? name.slice(sky.length + 1) : name}`;
}

/** Luminance (cd/m²) of the linear picture of the stage shown, in direction d, for an eye. */
function luminanceAt(d, eye) {
  const lum = state.loaded[linearOf(state.stage)];
  if (lum.entry.kind === 'lighting') {
    const p = pixelOf(d, manifest.width, manifest.height, eye);
    const rgb = composedAt(p.col, p.row);
    return { ...p, L: W[0] * rgb[0] + W[1] * rgb[1] + W[2] * rgb[2], rgb };
  }
  const p = pixelOf(d, lum.pic.width, lum.pic.height, eye);
  const [r, g, b] = pixelRGB(lum.pic, p.col, p.row);
  const L = manifest.luminance.efficacy * (W[0] * r + W[1] * g + W[2] * b) / lum.pic.exposure;
  return { ...p, L };
}

function fmt(L) {
  return L >= 100 ? L.toFixed(0) : L >= 1 ? L.toPrecision(3) : L.toPrecision(2);
}

// ------------------------------------------------------------------ desktop: look, point, read
function resize() {
  if (renderer.xr.isPresenting) return;
  renderer.setSize(window.innerWidth, window.innerHeight, false);
  camera.aspect = (state.sbs ? 0.5 : 1) * window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);

let drag = null;
canvas.addEventListener('pointerdown', (e) => { drag = { x: e.clientX, y: e.clientY, yaw: state.yaw, pitch: state.pitch }; canvas.setPointerCapture(e.pointerId); });
canvas.addEventListener('pointerup', () => { drag = null; });
canvas.addEventListener('pointermove', (e) => {
  state.pointer = { x: e.clientX, y: e.clientY };
  if (drag) {
    const k = camera.fov / window.innerHeight;
    state.yaw = drag.yaw + (e.clientX - drag.x) * k;
    state.pitch = Math.max(-89, Math.min(89, drag.pitch + (e.clientY - drag.y) * k));
  }
  readout();
});

/** The direction under the pointer at client (x, y), and the eye whose half it shows. */
function directionAt(x, y) {
  const r = canvas.getBoundingClientRect();
  let nx = (x - r.left) / r.width, eye = state.eye;
  if (state.sbs) { eye = nx < 0.5 ? 0 : 1; nx = (nx % 0.5) * 2; }
  const ndc = new THREE.Vector2(nx * 2 - 1, 1 - 2 * (y - r.top) / r.height);
  const ray = new THREE.Raycaster();
  camera.updateMatrixWorld();
  ray.setFromCamera(ndc, camera);
  return { d: ray.ray.direction.clone(), eye };
}

function readout() {
  if (!window.radpano.ready || !state.pointer || renderer.xr.isPresenting) return;
  const { d, eye } = directionAt(state.pointer.x, state.pointer.y);
  const p = luminanceAt(d, eye);
  $('readout').textContent = `${fmt(p.L)} cd/m²  ·  stage ${linearOf(state.stage)}, ${eye ? 'right' : 'left'} eye, az ${p.az.toFixed(1)}°, alt ${p.alt.toFixed(1)}°`;
  $('readout').dataset.cd = String(p.L);
}
window.radpano.readAt = (x, y) => { const { d, eye } = directionAt(x, y); return luminanceAt(d, eye); };

function drawLegend() {
  const c = $('legend'), g = c.getContext('2d');
  const w = c.width - 20, x0 = 10;
  for (let i = 0; i < w; i++) {
    const [r, gg, b] = ramp(i / (w - 1));
    g.fillStyle = `rgb(${r * 255},${gg * 255},${b * 255})`;
    g.fillRect(x0 + i, 4, 1, 22);
  }
  g.fillStyle = '#eee';
  g.font = '12px system-ui, sans-serif';
  g.textAlign = 'center';
  for (let e = Math.round(fcLog[0]); e <= Math.round(fcLog[1]); e++) {
    const x = x0 + (e - fcLog[0]) / (fcLog[1] - fcLog[0]) * (w - 1);
    g.fillRect(x, 26, 1, 4);
    g.fillText(e >= 0 && e < 4 ? String(10 ** e) : `1e${e}`, Math.min(c.width - 16, Math.max(14, x)), 41);
  }
  g.textAlign = 'left';
  g.fillText('cd/m², log scale', 4, c.height - 2);
}

// ------------------------------------------------------------------ controls
for (const s of manifest.stages) {
  const b = document.createElement('button');
  b.textContent = s.name;
  b.dataset.stage = s.name;
  b.title = s.kind === 'device' ? `T: the device mapping (from ${s.linear})` : `stage ${s.name}, linear`;
  b.addEventListener('click', () => showStage(s.name));
  $('stages').appendChild(b);
}
if (LIGHT) {
  const b = document.createElement('button');
  b.textContent = 'lighting';
  b.dataset.stage = 'lighting';
  b.title = `the luminaire groups of stage ${LIGHT.stage}, composed here: dimmers, colour, presets`;
  b.addEventListener('click', () => showStage('lighting'));
  $('stages').appendChild(b);
}
const stageNames = () => manifest.stages.map((s) => s.name).concat(LIGHT ? ['lighting'] : []);
const nextStage = (k) => {
  const names = stageNames();
  return showStage(names[(names.indexOf(state.stage) + k + names.length) % names.length]);
};
const toggleFC = () => { state.fc = !state.fc; applyUniforms(); };
const stepEV = (k) => { state.ev += k; applyUniforms(); };
$('fc').addEventListener('click', toggleFC);
$('evup').addEventListener('click', () => stepEV(1));
$('evdown').addEventListener('click', () => stepEV(-1));
$('eye').addEventListener('change', (e) => {
  state.sbs = e.target.value === 'sbs';
  state.eye = state.sbs ? 0 : +e.target.value;
  resize();
  readout();
});
window.addEventListener('keydown', (e) => {
  if (e.key === 'f' || e.key === 'F') toggleFC();
  else if (e.key === 'ArrowRight' || e.key === 'n') nextStage(1);
  else if (e.key === 'ArrowLeft' || e.key === 'p') nextStage(-1);
  else if (e.key === '+' || e.key === '=') stepEV(1);
  else if (e.key === '-') stepEV(-1);
});
window.radpano.showStage = showStage;


// ------------------------------------------------------------------ lighting (issue 31)
// The state: per group its dim (0..1), its colour rgb (unit luminance) and the CCT that
// gave it (null: a preset's own rgb); the preset it equals (null once changed: "custom");
// the group the headset's controls act on; which exposure maps it to the display.
state.light = LIGHT ? { groups: [], preset: null, sel: 0, own: params.get('mapping') === 'own' } : null;

/** The table's unit-luminance RGB at kelvin, linear between entries (clamped to the
 *  table): the operations of radpano.viewer.cct_rgb, in its order. */
export function cctRGB(table, kelvin) {
  const rgb = table.rgb;
  let x = (kelvin - table.min_k) / table.step_k;
  x = Math.min(Math.max(x, 0), rgb.length - 1);
  const i = Math.min(Math.floor(x), rgb.length - 2), t = x - i;
  return [0, 1, 2].map((c) => rgb[i][c] + (rgb[i + 1][c] - rgb[i][c]) * t);
}

/** Group i's factor per channel: dim · rgb / nominal_rgb · 179 / EXPOSURE (cd/m² of the
 *  stored value), as radpano.viewer.group_factors. */
function gainOf(i) {
  const g = LIGHT.groups[i], s = state.light.groups[i];
  return [0, 1, 2].map((c) => s.dim * s.rgb[c] / g.nominal_rgb[c] * manifest.luminance.efficacy / g.exposure);
}
function updateGains() {
  for (let i = 0; i < NG; i++) gainVecs[i].fromArray(gainOf(i));
}

/** The composition at a pixel of the whole picture, cd/m² per channel, from the decoded
 *  group pixels in double precision (the probe's reading). */
function composedAt(col, row) {
  const pics = state.loaded.lighting.pics, out = [0, 0, 0];
  for (let i = 0; i < NG; i++) {
    const f = gainOf(i), v = pixelRGB(pics[i], col, row);
    for (let c = 0; c < 3; c++) out[c] += f[c] * v[c];
  }
  return out;
}

/** The same pixel composed by the shader (its composeTexel, float32), read back. */
let probeRig = null;
function gpuComposedAt(col, row) {
  if (!probeRig) {
    const mat = new THREE.ShaderMaterial({
      vertexShader: PROBE_VERT, fragmentShader: FRAG_SRC, depthTest: false, depthWrite: false,
      uniforms: { ...patches[0].material.uniforms, ...lightingUniforms(), tile: { value: new THREE.Vector4() } },
    });
    mat.uniforms.probe.value = true;
    const scene_ = new THREE.Scene();
    scene_.add(new THREE.Mesh(new THREE.PlaneGeometry(2, 2), mat));
    probeRig = { mat, scene: scene_, cam: new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1),
      target: new THREE.WebGLRenderTarget(1, 1, { type: THREE.FloatType }) };
  }
  const half = manifest.height / 2, eye = row >= half ? 1 : 0, r = row - eye * half;
  const k = grid.tiles.findIndex((t) => col >= t.x0 && col < t.x1 && r >= t.y0 && r < t.y1);
  const tl = grid.tiles[k], u = probeRig.mat.uniforms;
  updateGains();
  u.groups.value = state.loaded.lighting.tex[eye][k];
  u.probeTexel.value.set(col - (tl.x0 - 1), r - (tl.y0 - 1));
  u.tile.value.set(tl.x0 - 1, tl.y0 - 1, tl.x1 - tl.x0 + 2, tl.y1 - tl.y0 + 2);
  if (renderer.xr.isPresenting) throw new Error('the GPU probe reads back on the desktop view only');
  const px = new Float32Array(4), was = renderer.getRenderTarget();
  renderer.setRenderTarget(probeRig.target);
  renderer.render(probeRig.scene, probeRig.cam);
  renderer.readRenderTargetPixels(probeRig.target, 0, 0, 1, 1, px);
  renderer.setRenderTarget(was);
  return [px[0], px[1], px[2]];
}

const presetOf = (name) => LIGHT.presets.find((p) => p.name === name);
/** The exposure k the display maps with: the reference preset's (absolute: a dimmer
 *  scene looks dimmer), or with "own mapping" the current preset's own (custom: none). */
function mapping() {
  if (state.light.own && state.light.preset !== null) {
    return { k: presetOf(state.light.preset).exposure, kind: 'own', of: state.light.preset };
  }
  return { k: LIGHT.reference_exposure, kind: 'reference', of: LIGHT.reference_preset };
}
function mappingText() {
  const m = mapping();
  if (m.kind === 'own') return `mapping: own (preset ${m.of})`;
  return `mapping: reference (${m.of})${state.light.own ? ' — own mapping needs a preset' : ''}`;
}

function applyPreset(name, source = null) {
  const p = presetOf(name);
  if (!p) throw new Error(`no preset ${name}`);
  state.light.groups = LIGHT.groups.map((g) => {
    const s = p.groups[g.name];      // a group the preset leaves out is off
    return s ? { dim: s.dim, rgb: s.rgb.slice(), cct_k: s.cct_k ?? null }
      : { dim: 0, rgb: g.nominal_rgb.slice(), cct_k: g.nominal_cct_k ?? null };
  });
  state.light.preset = name;
  lightingChanged();
  if (source) logEvent(source, 'preset');
}
function setDim(i, dim, source = null) {
  state.light.groups[i].dim = Math.min(1, Math.max(0, dim));
  state.light.preset = null;
  lightingChanged();
  if (source) logEvent(source, 'dim', i);
}
function setCCT(i, kelvin, source = null) {
  if (!LIGHT.groups[i].recolourable) return;
  const t = LIGHT.cct_table;
  const k = Math.min(t.max_k, Math.max(t.min_k, kelvin));
  Object.assign(state.light.groups[i], { cct_k: k, rgb: cctRGB(t, k) });
  state.light.preset = null;
  lightingChanged();
  if (source) logEvent(source, 'cct', i);
}
function selectGroup(i, source = null) {
  state.light.sel = ((i % NG) + NG) % NG;
  lightingChanged();
  if (source) logEvent(source, 'group', state.light.sel);
}
function stepPreset(k, source = null) {
  const names = LIGHT.presets.map((p) => p.name);
  const at = state.light.preset === null ? (k > 0 ? -1 : 0) : names.indexOf(state.light.preset);
  applyPreset(names[((at + k) % names.length + names.length) % names.length], source);
}
function setOwnMapping(on, source = null) {
  state.light.own = Boolean(on);
  lightingChanged();
  if (source) logEvent(source, `mapping:${state.light.own ? 'own' : 'reference'}`);
}
function lightingChanged() {
  if (state.stage === 'lighting' && state.loaded.lighting) applyUniforms();
  else updateLightingPanel();
  readout();
}
function describeLighting() {
  const m = mapping();
  return {
    preset: state.light.preset === null ? 'custom' : state.light.preset, sel: state.light.sel,
    mapping: m.kind, k: m.k, text: mappingText(),
    groups: state.light.groups.map((s, i) => ({ name: LIGHT.groups[i].name, dim: s.dim, cct_k: s.cct_k, rgb: s.rgb.slice() })),
  };
}

// the on-screen panel: a preset selector, the preset's name, the mapping, a row per group
const fmtDim = (d) => `${(100 * d).toFixed(d * 100 % 1 ? 1 : 0)} %`;
const fmtCCT = (i) => {
  const s = state.light.groups[i];
  if (!LIGHT.groups[i].recolourable) return 'mixed colour';
  return s.cct_k === null ? 'preset colour' : `${Math.round(s.cct_k)} K`;
};
function buildLightingPanel() {
  const sel = $('preset');
  for (const p of LIGHT.presets) sel.appendChild(Object.assign(document.createElement('option'), { value: p.name, textContent: p.name }));
  sel.appendChild(Object.assign(document.createElement('option'), { value: '', textContent: 'custom', disabled: true }));
  sel.addEventListener('change', () => applyPreset(sel.value, 'ui'));
  $('own').addEventListener('click', () => setOwnMapping(!state.light.own, 'ui'));
  const t = LIGHT.cct_table;
  LIGHT.groups.forEach((g, i) => {
    const row = document.createElement('div');
    row.className = 'group';
    row.dataset.group = String(i);
    row.innerHTML = `<span class="gname"></span>
      <input type="range" class="dim" min="0" max="100" step="1" title="dimmer, %">
      <span class="dimv"></span>
      <input type="range" class="cct" min="${t.min_k}" max="${t.max_k}" step="${t.step_k}" title="CCT, K">
      <span class="cctv"></span>`;
    row.querySelector('.gname').textContent = g.name;
    const dim = row.querySelector('.dim'), cct = row.querySelector('.cct');
    cct.disabled = !g.recolourable;
    if (!g.recolourable) cct.title = 'mixed colours in this group: no CCT';
    dim.addEventListener('input', () => setDim(i, dim.value / 100));
    dim.addEventListener('change', () => setDim(i, dim.value / 100, 'ui'));
    cct.addEventListener('input', () => setCCT(i, +cct.value));
    cct.addEventListener('change', () => setCCT(i, +cct.value, 'ui'));
    row.querySelector('.gname').addEventListener('click', () => selectGroup(i, 'ui'));
    $('groups').appendChild(row);
  });
}
function updateLightingPanel() {
  if (!LIGHT) return;
  $('lighting').style.display = state.stage === 'lighting' ? 'block' : 'none';
  const name = state.light.preset === null ? 'custom' : state.light.preset;
  $('preset').value = state.light.preset === null ? '' : state.light.preset;
  $('preset-name').textContent = name;
  $('own').classList.toggle('on', state.light.own);
  $('mapping').textContent = mappingText();
  for (const row of $('groups').children) {
    const i = +row.dataset.group, s = state.light.groups[i];
    const dim = row.querySelector('.dim'), cct = row.querySelector('.cct');
    if (document.activeElement !== dim) dim.value = String(Math.round(100 * s.dim));
    if (document.activeElement !== cct && s.cct_k !== null) cct.value = String(s.cct_k);
    row.querySelector('.dimv').textContent = fmtDim(s.dim);
    row.querySelector('.cctv').textContent = fmtCCT(i);
    row.classList.toggle('sel', i === state.light.sel);
  }
}
if (LIGHT) {
  buildLightingPanel();
  const asked = params.get('preset');
  applyPreset(asked && presetOf(asked) ? asked : LIGHT.reference_preset);
  window.radpano.lighting = {
    describe: describeLighting, applyPreset, setDim, setCCT, selectGroup, stepPreset,
    setOwnMapping, cctRGB: (k) => cctRGB(LIGHT.cct_table, k), composedAt,
    gpuComposedAt, gpuReadAt: (x, y) => {
      const { d, eye } = directionAt(x, y), p = pixelOf(d, manifest.width, manifest.height, eye);
      const rgb = gpuComposedAt(p.col, p.row);
      return { ...p, rgb, L: W[0] * rgb[0] + W[1] * rgb[1] + W[2] * rgb[2] };
    },
  };
}

// ------------------------------------------------------------------ WebXR
// Reticle: a ring where the controller's ray (or, without one, the gaze) points, with the
// luminance under it on a small label; 'select' steps the stage, 'squeeze' false colour.
const reticle = new THREE.Group();
const ring = new THREE.Mesh(new THREE.RingGeometry(0.012, 0.018, 32),
  new THREE.MeshBasicMaterial({ color: 0xffffff, depthTest: false, transparent: true }));
// a canvas cleared to a translucent black board, white ink: the in-VR label and panel
function board(canvas, alpha) {
  const g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  g.fillStyle = `rgba(0,0,0,${alpha})`;
  g.fillRect(0, 0, canvas.width, canvas.height);
  g.fillStyle = '#fff';
  return g;
}
// one centred line on a 512-wide board (the reticle's cd/m² label, the headset's glare
// label), its texture marked for upload
function boardText(canvas, tex, text, fontPx, y) {
  const g = board(canvas, 0.6);
  g.font = `${fontPx}px system-ui, sans-serif`;
  g.textAlign = 'center';
  g.fillText(text, canvas.width / 2, y);
  tex.needsUpdate = true;
}
const labelCanvas = Object.assign(document.createElement('canvas'), { width: 512, height: 96 });
const labelTex = new THREE.CanvasTexture(labelCanvas);
const label = new THREE.Mesh(new THREE.PlaneGeometry(0.32, 0.06),
  new THREE.MeshBasicMaterial({ map: labelTex, depthTest: false, transparent: true }));
label.position.set(0, -0.06, 0);
reticle.add(ring, label);
reticle.renderOrder = 10;
ring.renderOrder = label.renderOrder = 10;
reticle.visible = false;
scene.add(reticle);
const RETICLE_DISTANCE = 20;        // m; inside the spheres (50 m)
const controller = renderer.xr.getController(0);
const ray = new THREE.Line(new THREE.BufferGeometry().setFromPoints(
  [new THREE.Vector3(0, 0, 0), new THREE.Vector3(0, 0, -RETICLE_DISTANCE)]),
new THREE.LineBasicMaterial({ color: 0xffffff, transparent: true, opacity: 0.5 }));
ray.visible = false;
controller.add(ray);
scene.add(controller);
controller.addEventListener('connected', (e) => { controller.userData.source = e.data; });
controller.addEventListener('disconnected', () => { controller.userData.source = null; });
controller.addEventListener('select', () => nextStage(1));
controller.addEventListener('squeeze', toggleFC);

let lastLabel = '';
function updateReticle() {
  const head = renderer.xr.getCamera();
  const origin = new THREE.Vector3(), dir = new THREE.Vector3(0, 0, -1);
  const src = controller.userData.source;
  if (src && src.targetRayMode === 'tracked-pointer') {
    controller.getWorldPosition(origin);
    dir.applyQuaternion(controller.getWorldQuaternion(new THREE.Quaternion()));
  } else {
    head.getWorldPosition(origin);
    dir.applyQuaternion(head.getWorldQuaternion(new THREE.Quaternion()));
  }
  // far along the ray, so that it sits on the panorama point it reads (which is at
  // infinity: no parallax between the ray's origin and the eyes); scaled to stay the size
  // it would be at 1.2 m
  reticle.position.copy(origin).addScaledVector(dir, RETICLE_DISTANCE);
  reticle.scale.setScalar(RETICLE_DISTANCE / 1.2);
  reticle.lookAt(origin);
  reticle.visible = true;
  ray.visible = Boolean(src && src.targetRayMode === 'tracked-pointer');
  const p = luminanceAt(dir, 0);
  const text = `${fmt(p.L)} cd/m²  ·  ${state.stage}${state.fc ? ' · false colour' : ''}`;
  if (text !== lastLabel) {
    boardText(labelCanvas, labelTex, text, 44, 64);
    lastLabel = text;
  }
  window.radpano.xrReadout = p;
}

// A WebXR equirect layer (stereo-top-bottom) shows stage T at the panorama's resolution
// where the browser has layers; otherwise, and for the linear stages and false colour,
// the per-eye spheres do. ?layers=0 forces the spheres.
const xr = { layer: null, projection: null, uploaded: false };
window.radpano.xr = xr;
function layerWanted() {
  return xr.layer && state.stage === manifest.default && !state.fc;
}
function updateLayer() {
  const session = renderer.xr.getSession();
  if (!session || !xr.layer) return;
  const on = layerWanted();
  session.updateRenderState({ layers: on ? [xr.layer, xr.projection] : [xr.projection] });
  for (const s of spheres) s.visible = !on;
  renderer.setClearAlpha(on ? 0 : 1);
}
async function startLayer(session) {
  if (params.get('layers') === '0' || typeof XRWebGLBinding === 'undefined' ||
      !('createEquirectLayer' in XRWebGLBinding.prototype) || !session.renderState.layers) return;
  xr.projection = session.renderState.layers[0];
  if (!xr.projection) return;
  const binding = renderer.xr.getBinding();
  xr.binding = binding;
  xr.layer = binding.createEquirectLayer({
    space: renderer.xr.getReferenceSpace(), viewPixelWidth: manifest.width,
    viewPixelHeight: manifest.height / 2, layout: 'stereo-top-bottom', radius: 0,
    centralHorizontalAngle: 2 * Math.PI, upperVerticalAngle: Math.PI / 2,
    lowerVerticalAngle: -Math.PI / 2,
  });
  // a layer's texture is a WebGL texture (t = 0 the bottom row): the picture goes in
  // flipped, its first row at the top, so its top half (the left eye) is the upper half of
  // stereo-top-bottom (UNPACK_FLIP_Y does not apply to an ImageBitmap: flip it here)
  xr.bitmap = await createImageBitmap(state.loaded[manifest.default].bitmap,
    { imageOrientation: 'flipY' });
  xr.uploaded = false;
  updateLayer();
}
function drawLayer(frame) {
  if (!xr.layer || !layerWanted() || (xr.uploaded && !xr.layer.needsRedraw)) return;
  const gl = renderer.getContext();
  const sub = xr.binding.getSubImage(xr.layer, frame);
  gl.bindTexture(gl.TEXTURE_2D, sub.colorTexture);
  gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, manifest.width, manifest.height, gl.RGBA,
    gl.UNSIGNED_BYTE, xr.bitmap);
  renderer.resetState();
  xr.uploaded = true;
}


// The lighting in the headset: the thumbstick (up/down) moves the selected group's dimmer,
// A/X steps the group, B/Y the preset; a panel below the line of sight says which group,
// its dim and CCT, the preset and the mapping. Only in the lighting mode.
const DIM_RATE = 0.5;          // per second at full deflection
const DEADZONE = 0.15;
const panelCanvas = Object.assign(document.createElement('canvas'), { width: 640, height: 256 });
const panelTex = new THREE.CanvasTexture(panelCanvas);
const panel = new THREE.Mesh(new THREE.PlaneGeometry(0.5, 0.2),
  new THREE.MeshBasicMaterial({ map: panelTex, depthTest: false, transparent: true }));
panel.renderOrder = 11;
panel.visible = false;
scene.add(panel);
const xrInput = { buttons: {}, moving: false, lastLog: 0, lastT: null };
let lastPanel = '';
function panelLines() {
  const i = state.light.sel, g = LIGHT.groups[i], s = state.light.groups[i];
  return [`group ${i + 1}/${NG}: ${g.name}`, `dim ${fmtDim(s.dim)}  ·  ${fmtCCT(i)}`,
    `preset: ${state.light.preset === null ? 'custom' : state.light.preset}`, mappingText()];
}
function updatePanel(head) {
  panel.visible = state.stage === 'lighting';
  if (!panel.visible) return;
  const pos = new THREE.Vector3(), q = new THREE.Quaternion();
  head.getWorldPosition(pos);
  head.getWorldQuaternion(q);
  panel.position.copy(pos).add(new THREE.Vector3(0, -0.32, -1.0).applyQuaternion(q));
  panel.quaternion.copy(q);
  const lines = panelLines(), text = lines.join('\n');
  window.radpano.xrPanel = lines;
  if (text === lastPanel) return;
  const g = board(panelCanvas, 0.65);
  lines.forEach((l, k) => { g.font = k === 3 ? '28px system-ui, sans-serif' : '40px system-ui, sans-serif'; g.fillText(l, 20, 52 + 58 * k); });
  panelTex.needsUpdate = true;
  lastPanel = text;
}
function pollLightingInput(t) {
  const dt = xrInput.lastT === null ? 0 : Math.min(0.1, (t - xrInput.lastT) / 1000);
  xrInput.lastT = t;
  const session = renderer.xr.getSession();
  if (!session || state.stage !== 'lighting') return;
  let y = 0;
  for (const src of session.inputSources) {
    const gp = src.gamepad;
    if (!gp) continue;
    const hand = src.handedness;
    const ax = gp.axes.length >= 4 ? gp.axes[3] : (gp.axes[1] || 0);
    if (Math.abs(ax) > Math.abs(y)) y = ax;
    const pressed = [4, 5].map((b) => Boolean(gp.buttons[b] && gp.buttons[b].pressed));
    const was = xrInput.buttons[hand] || [false, false];
    if (pressed[0] && !was[0]) selectGroup(state.light.sel + 1, 'xr');   // A / X
    if (pressed[1] && !was[1]) stepPreset(1, 'xr');                     // B / Y
    xrInput.buttons[hand] = pressed;
  }
  const i = state.light.sel;
  if (Math.abs(y) > DEADZONE) {
    // up is −y on an xr-standard thumbstick
    setDim(i, state.light.groups[i].dim - y * DIM_RATE * dt);
    xrInput.moving = true;
    if (t - xrInput.lastLog > 500) { logEvent('xr', 'dim', i); xrInput.lastLog = t; }
  } else if (xrInput.moving) {
    xrInput.moving = false;
    logEvent('xr', 'dim', i);          // where the push ended
    xrInput.lastLog = t;
  }
}

renderer.xr.addEventListener('sessionstart', async () => {
  camera.layers.set(0);                          // the XR cameras add layer 1 / 2 per eye
  await startLayer(renderer.xr.getSession());
});
renderer.xr.addEventListener('sessionend', () => {
  xr.layer = null;
  for (const s of spheres) s.visible = true;
  renderer.setClearAlpha(1);
  reticle.visible = false;
  panel.visible = false;
  resize();
});

async function enterVR() {
  const session = await navigator.xr.requestSession('immersive-vr', { optionalFeatures: ['layers'] });
  await renderer.xr.setSession(session);
  return session;
}
window.radpano.enterVR = enterVR;
if (navigator.xr) {
  navigator.xr.isSessionSupported('immersive-vr').then((ok) => {
    if (!ok) return;
    $('vr').style.display = '';
    $('vr').addEventListener('click', () => enterVR().catch((e) => { $('status').textContent = `VR: ${e.message}`; }));
  });
}

// ------------------------------------------------------------------ glare where one looks
// With the manifest's "glare" (glare.json, the glare study: for a grid of gaze directions,
// azimuth from the model's +X counter-clockwise and elevation, each eye's DGP, Ev and
// glare sources from evalglare), a readout "DGP · Ev" for the gaze: the camera's forward
// vector, its azimuth on the page (atan2(−d.x, −d.z), from the panorama's centre column)
// plus the manifest's forward_azimuth_deg (the model's azimuth the centre column faces),
// interpolated between the grid's directions, bilinearly in azimuth (wrapping at 360°)
// and elevation (clamped to the grid's). The table read is the eye's shown on the desktop
// (the left eye's, side by side); in the headset the left eye's only: one readout, under
// the reticle's label, is enough there (the eyes' tables differ by what 6 cm of parallax
// shows). "glare sources" (G; the thumbstick's press in the headset) outlines, in false
// colour, the sources of the grid direction nearest the gaze: a ring round each source's
// direction of its solid angle's angular radius acos(1 − ω/2π). Without "glare" none of
// this exists.
const mod360 = (a) => ((a % 360) + 360) % 360;

/** A direction on the page (three.js, Y up, −Z the centre column) as the model's azimuth
 *  (degrees from +X counter-clockwise, 0 ≤ az < 360) and elevation, the centre column
 *  facing azimuth forwardDeg. */
export function sceneAngles(d, forwardDeg) {
  const n = Math.hypot(d.x, d.y, d.z);
  return { az: mod360(Math.atan2(-d.x, -d.z) * 180 / Math.PI + forwardDeg),
    el: Math.asin(Math.max(-1, Math.min(1, d.y / n))) * 180 / Math.PI };
}

/** The model's direction v = [x, y, z] (Radiance: Z up) on the page, a unit vector: turned
 *  by −forwardDeg about Z, then its +X ahead (−Z), +Y to the left (−X), Z up (+Y). */
export function pageDirection(v, forwardDeg) {
  const a = forwardDeg * Math.PI / 180, c = Math.cos(a), s = Math.sin(a);
  const x = c * v[0] + s * v[1], y = c * v[1] - s * v[0];
  return new THREE.Vector3(-y, v[2], -x).normalize();
}

/** glare.json's eyes as grids: per eye its rows of one elevation, ascending, each row's
 *  entries by azimuth (0 ≤ az < 360, ascending). Throws, naming the entry, on anything
 *  the readout or the outlines could not use. */
export function glareTable(doc) {
  if (!doc || typeof doc !== 'object' || !doc.eyes || typeof doc.eyes !== 'object') {
    throw new Error('no "eyes" in it');
  }
  const out = {};
  for (const eye of ['left', 'right']) {
    const list = doc.eyes[eye];
    if (!Array.isArray(list) || !list.length) throw new Error(`no table for the ${eye} eye`);
    const rows = new Map();
    list.forEach((e, i) => {
      const where = `the ${eye} eye's entry ${i}`;
      const num = (v, what) => {
        if (typeof v !== 'number' || !Number.isFinite(v)) throw new Error(`${where}: ${what} is ${JSON.stringify(v)}`);
        return v;
      };
      if (!e || typeof e !== 'object') throw new Error(`${where} is ${JSON.stringify(e)}`);
      const az = mod360(num(e.azimuth_deg, 'azimuth_deg')), el = num(e.elevation_deg, 'elevation_deg');
      num(e.dgp, 'dgp');
      num(e.ev_lx, 'ev_lx');
      if (!Array.isArray(e.sources ?? [])) throw new Error(`${where}: sources is not a list`);
      (e.sources ?? []).forEach((s, k) => {
        const d = s && s.direction;
        if (!Array.isArray(d) || d.length !== 3) throw new Error(`${where}: source ${k} has no direction [x, y, z]`);
        d.forEach((x) => num(x, `source ${k}'s direction`));
        if (!Math.hypot(...d)) throw new Error(`${where}: source ${k}'s direction is zero`);
        const om = num(s.omega_sr, `source ${k}'s omega_sr`);
        if (om < 0 || om > 4 * Math.PI) throw new Error(`${where}: source ${k}'s omega_sr ${om} is no solid angle`);
      });
      if (!rows.has(el)) rows.set(el, []);
      rows.get(el).push({ az, e });
    });
    out[eye] = [...rows.keys()].sort((a, b) => a - b).map((el) => {
      const row = rows.get(el).sort((a, b) => a.az - b.az);
      row.forEach((x, k) => {
        if (k && x.az === row[k - 1].az) throw new Error(`the ${eye} eye: azimuth ${x.az}° twice at elevation ${el}°`);
      });
      return { el, az: row.map((x) => x.az), entries: row.map((x) => x.e) };
    });
  }
  return out;
}

/** The entries either side of azimuth x (0 ≤ x < 360) in a row's ascending azimuths,
 *  across the 360° seam past the last: [i, j, t], t the weight of j. */
function azimuthBracket(az, x) {
  const n = az.length;
  if (n === 1) return [0, 0, 0];
  let j = az.findIndex((a) => a > x);
  if (j < 0) j = 0;
  const i = (j + n - 1) % n;
  return [i, j, mod360(x - az[i]) / mod360(az[j] - az[i])];
}

/** DGP and Ev (lx) of a grid (glareTable's) at the model's azimuth and elevation: linear
 *  in azimuth along the two rows of elevation either side, then linear between them, the
 *  elevation clamped to the rows' (one row: azimuth alone). */
export function glareAt(grid, azimuth, elevation) {
  const x = mod360(azimuth), last = grid.length - 1;
  const el = Math.min(grid[last].el, Math.max(grid[0].el, elevation));
  let k = 0;
  while (k < last - 1 && grid[k + 1].el <= el) k++;
  const rows = last ? [grid[k], grid[k + 1]] : [grid[0]];
  const s = last ? (el - rows[0].el) / (rows[1].el - rows[0].el) : 0;
  const along = rows.map((row) => {
    const [i, j, t] = azimuthBracket(row.az, x), a = row.entries[i], b = row.entries[j];
    return { dgp: a.dgp * (1 - t) + b.dgp * t, ev_lx: a.ev_lx * (1 - t) + b.ev_lx * t };
  });
  if (!last) return along[0];
  return { dgp: along[0].dgp * (1 - s) + along[1].dgp * s, ev_lx: along[0].ev_lx * (1 - s) + along[1].ev_lx * s };
}

/** The grid's entry whose direction is nearest (the largest cosine) to (azimuth, elevation). */
function nearestEntry(grid, azimuth, elevation) {
  const r = Math.PI / 180, dir = (az, el) => [Math.cos(el * r) * Math.cos(az * r), Math.cos(el * r) * Math.sin(az * r), Math.sin(el * r)];
  const g = dir(azimuth, elevation);
  let best = null, most = -Infinity;
  for (const row of grid) {
    row.az.forEach((az, i) => {
      const d = dir(az, row.el), c = d[0] * g[0] + d[1] * g[1] + d[2] * g[2];
      if (c > most) { most = c; best = row.entries[i]; }
    });
  }
  return best;
}

const glare = { file: GLARE_FILE, grid: null, error: null, readout: null, marked: null, xrText: null };
const GLARE_FORWARD = manifest.forward_azimuth_deg || 0;
const MARK_DISTANCE = 40;          // m; inside the spheres (50 m)
const MARK_OUTLINE = 0.35;         // degrees: the black ring outside the white one
const MARK_LEAST = 0.25;           // degrees: the least ring drawn (a source of a pixel or two)
const glareMarks = new THREE.Group();
let glareEl = null, glareLabel = null, glareLabelCanvas = null, glareLabelTex = null, lastGlareText = '';

/** A source's outline: a white ring at its angular radius and a black one just outside
 *  (seen on every colour of the ramp), round its direction on the page, on both eyes'
 *  layers; userData holds the source and its radius. */
function sourceMark(src) {
  const rho = Math.acos(Math.max(-1, 1 - src.omega_sr / (2 * Math.PI))) * 180 / Math.PI;
  const mark = new THREE.Group();
  for (const [deg, colour] of [[Math.max(rho, MARK_LEAST), 0xffffff], [Math.max(rho, MARK_LEAST) + MARK_OUTLINE, 0x000000]]) {
    const a = deg * Math.PI / 180, R = MARK_DISTANCE;
    const pts = Array.from({ length: 72 }, (_, k) => {
      const t = 2 * Math.PI * k / 72;
      return new THREE.Vector3(R * Math.sin(a) * Math.cos(t), R * Math.sin(a) * Math.sin(t), -R * Math.cos(a));
    });
    const loop = new THREE.LineLoop(new THREE.BufferGeometry().setFromPoints(pts),
      new THREE.LineBasicMaterial({ color: colour, depthTest: false, depthWrite: false }));
    loop.layers.set(1);              // both eyes' spheres' layers (three's XR cameras: 1 left, 2 right)
    loop.layers.enable(2);
    loop.renderOrder = 5;
    mark.add(loop);
  }
  mark.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, -1), pageDirection(src.direction, GLARE_FORWARD));
  mark.userData = { source: src, radius_deg: rho };
  return mark;
}

/** The outlines for an entry (null: none), replacing those shown. */
function markSources(entry) {
  for (const m of glareMarks.children.slice()) {
    for (const loop of m.children) { loop.geometry.dispose(); loop.material.dispose(); }
    glareMarks.remove(m);
  }
  for (const src of (entry && entry.sources) || []) glareMarks.add(sourceMark(src));
  glare.marked = entry;
}

/** The outlines as drawn, for the tests: each ring's centre direction on the page (the
 *  mean of its white ring's points, from the eye) and its angular radius, measured from
 *  the points. */
function describeMarks() {
  glareMarks.updateMatrixWorld(true);
  return glareMarks.children.map((m) => {
    const pos = m.children[0].geometry.attributes.position, p = new THREE.Vector3(), c = new THREE.Vector3();
    const pts = [];
    for (let k = 0; k < pos.count; k++) {
      p.fromBufferAttribute(pos, k).applyMatrix4(m.children[0].matrixWorld).sub(glareMarks.position);
      pts.push(p.clone());
      c.add(p);
    }
    c.normalize();
    const drawn = pts.reduce((s, q) => s + q.angleTo(c), 0) / pts.length * 180 / Math.PI;
    return { direction: c.toArray(), drawn_deg: drawn, radius_deg: m.userData.radius_deg,
      lum_cd_m2: m.userData.source.lum_cd_m2 ?? null };
  });
}

/** The readout (and the outlines) for a camera's gaze, the table of eye (0 left, 1 right). */
function updateGlare(cam, eye) {
  if (!glare.grid) return;
  const { az, el } = sceneAngles(cam.getWorldDirection(new THREE.Vector3()), GLARE_FORWARD);
  const name = eye ? 'right' : 'left', grid = glare.grid[name], v = glareAt(grid, az, el);
  const text = `DGP ${v.dgp.toFixed(2)} · Ev ${fmt(v.ev_lx)} lx`;
  glare.readout = { azimuth_deg: az, elevation_deg: el, dgp: v.dgp, ev_lx: v.ev_lx, eye: name, text };
  const want = state.glareSources && state.fc ? nearestEntry(grid, az, el) : null;
  if (want !== glare.marked) markSources(want);
  cam.getWorldPosition(glareMarks.position);           // with the spheres, head-locked
  if (renderer.xr.isPresenting) {
    glareLabel.visible = true;
    const xrText = `${text}  ·  gaze, left eye`;
    glare.xrText = xrText;
    if (xrText === lastGlareText) return;
    boardText(glareLabelCanvas, glareLabelTex, xrText, 36, 52);
    lastGlareText = xrText;
    return;
  }
  const line = `${text}  ·  gaze ${az.toFixed(1)}° from +X, el ${el.toFixed(1)}°, ${name} eye`;
  if (glareEl.textContent !== line) glareEl.textContent = line;
}

function toggleGlareSources() {
  state.glareSources = !state.glareSources;
  $('glare-src').classList.toggle('on', state.glareSources);
}

/** The thumbstick's press (xr-standard button 3) on any controller toggles the outlines. */
const glareButtons = {};
function pollGlareInput() {
  const session = renderer.xr.getSession();
  if (!session) return;
  for (const src of session.inputSources) {
    const b = src.gamepad && src.gamepad.buttons[3], pressed = Boolean(b && b.pressed);
    if (pressed && !glareButtons[src.handedness]) toggleGlareSources();
    glareButtons[src.handedness] = pressed;
  }
}

/** glare.json fetched and checked; a failure is kept in glare.error (and shown), the rest
 *  of the viewer going on without the readout. */
async function loadGlare() {
  try {
    const r = await fetch(GLARE_FILE);
    if (!r.ok) throw new Error(`${r.status} ${r.statusText}`);
    glare.grid = glareTable(await r.json());
    glareEl.textContent = 'DGP …';
  } catch (e) {
    glare.error = `${GLARE_FILE}: ${e.message}`;
    glareEl.textContent = `glare: error: ${glare.error}`;
    glareEl.classList.add('error');
  }
}

let glareLoading = null;
if (GLARE_FILE) {
  state.glareSources = false;
  scene.add(glareMarks);
  glareEl = Object.assign(document.createElement('div'), { id: 'glare', textContent: 'glare: loading…' });
  document.body.appendChild(glareEl);
  const b = Object.assign(document.createElement('button'), { id: 'glare-src', textContent: 'glare sources',
    title: 'outline the glare sources of the grid direction nearest the gaze, in false colour (G)' });
  b.addEventListener('click', toggleGlareSources);
  $('fc').after(b);
  window.addEventListener('keydown', (e) => { if (e.key === 'g' || e.key === 'G') toggleGlareSources(); });
  // in the headset: a second label under the reticle's
  glareLabelCanvas = Object.assign(document.createElement('canvas'), { width: 512, height: 72 });
  glareLabelTex = new THREE.CanvasTexture(glareLabelCanvas);
  glareLabel = new THREE.Mesh(new THREE.PlaneGeometry(0.32, 0.045),
    new THREE.MeshBasicMaterial({ map: glareLabelTex, depthTest: false, transparent: true }));
  glareLabel.position.set(0, -0.115, 0);
  glareLabel.renderOrder = 10;
  glareLabel.visible = false;
  reticle.add(glareLabel);
  window.radpano.glare = Object.assign(glare, { marks: describeMarks, toggleSources: toggleGlareSources,
    glareAt, sceneAngles, pageDirection: (v, f) => pageDirection(v, f).toArray() });
  glareLoading = loadGlare();
}

// ------------------------------------------------------------------ the loop
renderer.setAnimationLoop((t, frame) => {
  if (renderer.xr.isPresenting) {
    const head = renderer.xr.getCamera();
    for (const s of spheres) s.position.setFromMatrixPosition(head.matrixWorld);   // head-locked
    updateReticle();
    if (LIGHT) { pollLightingInput(t); updatePanel(head); }
    if (GLARE_FILE) { pollGlareInput(); updateGlare(head, 0); }     // the left eye's table
    if (frame) drawLayer(frame);
    renderer.render(scene, camera);
    return;
  }
  camera.rotation.set(THREE.MathUtils.degToRad(state.pitch), THREE.MathUtils.degToRad(state.yaw), 0);
  for (const s of spheres) s.position.set(0, 0, 0);
  if (GLARE_FILE) updateGlare(camera, state.sbs ? 0 : state.eye);
  const w = window.innerWidth, h = window.innerHeight;
  if (state.sbs) {
    renderer.setScissorTest(true);
    for (const eye of [0, 1]) {
      renderer.setViewport(eye * w / 2, 0, w / 2, h);
      renderer.setScissor(eye * w / 2, 0, w / 2, h);
      camera.layers.set(eye + 1);
      renderer.render(scene, camera);
    }
    renderer.setScissorTest(false);
  } else {
    renderer.setViewport(0, 0, w, h);
    camera.layers.set(state.eye + 1);
    renderer.render(scene, camera);
  }
});

resize();
drawLegend();
try {
  await showStage(state.stage);
  if (glareLoading) {
    await glareLoading;
    if (glare.error) $('status').textContent = `error: ${glare.error}`;
  }
  window.radpano.ready = true;
  readout();
} catch (e) {
  $('status').textContent = `error: ${e.message}`;
  throw e;
}
