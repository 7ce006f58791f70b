// library.js: the room's motion library in the browser.
//
// The daemon serves each room's library at welcome.library.url: manifest.json
// (clips with file/frames/frame_time/unit_scale; segments as rows
// [clip, first, last, active, i1, i2, i3]) and the BVH clips beside it. The
// client renders every motion itself from these, so it loads them all once
// per library hash, with three.js's BVHLoader, and keeps per clip the
// per-frame joint rotations (and the root's position) as flat arrays that the
// player samples directly at any fractional frame.
import { BVHLoader } from 'three/addons/loaders/BVHLoader.js';

const cache = new Map(); // library hash -> Promise<Library>

export function loadLibrary(info, onProgress) {
  if (!cache.has(info.hash)) {
    const p = fetchLibrary(info, onProgress);
    p.catch(() => cache.delete(info.hash));
    cache.set(info.hash, p);
  }
  return cache.get(info.hash);
}

async function fetchText(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return r.text();
}

async function fetchLibrary(info, onProgress) {
  const base = info.url;
  const manifest = JSON.parse(await fetchText(base + 'manifest.json'));
  const loader = new BVHLoader();
  let done = 0;
  const clips = await Promise.all(manifest.clips.map(async (c) => {
    const bvh = loader.parse(await fetchText(base + c.file));
    onProgress?.(++done, manifest.clips.length);
    return toClip(c, bvh);
  }));
  const segments = manifest.segments.map(([clip, first, last, active]) =>
    ({ clip, first, last, active: !!active }));
  return {
    name: manifest.name, fps: manifest.fps || info.fps, clips, segments,
    skeleton: clips[0].skeleton, unitScale: manifest.clips[0].unit_scale || 1,
  };
}

// Per joint name: quaternion values (4 per frame), and for the root the
// position (3 per frame). BVHLoader's tracks are named "Joint.quaternion".
function toClip(meta, bvh) {
  const quats = new Map(), positions = new Map();
  for (const t of bvh.clip.tracks) {
    const [name, prop] = t.name.split('.');
    (prop === 'quaternion' ? quats : positions).set(name, t.values);
  }
  const frames = quats.values().next().value.length / 4;
  return { name: meta.name, frames, quats, positions, skeleton: bvh.skeleton };
}
