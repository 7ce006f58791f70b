// figures.js: the 3D room: floor, light, orbit camera, and one figure per
// avatar played from its gesture events.
//
// A figure is the library's skeleton (cloned bones) with a capsule on every
// bone-to-child link and a sphere for the head, so it reads as a body, not a
// wire. Playback follows PROTOCOL.md: the event with the latest start_time
// <= server now is playing, from its frame at start_time, at the library's
// fps; a late event is entered further in; past the segment's last frame the
// last frame is held. Across a transition the previous pose is blended into
// the new one over BLEND_S seconds.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const BLEND_S = 0.2;
const SPACING = 1.2; // metres between figures

export class Stage {
  constructor(canvas) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(devicePixelRatio, 2));
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xdfe6ee);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.05, 100);
    this.camera.position.set(0, 1.5, 4.5);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.set(0, 1.0, 0);
    this.controls.update();
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.8);
    sun.position.set(2, 5, 3);
    this.scene.add(sun);
    const floor = new THREE.Mesh(new THREE.CircleGeometry(8, 48),
      new THREE.MeshStandardMaterial({ color: 0xb9c2b0, roughness: 0.95 }));
    floor.rotation.x = -Math.PI / 2;
    this.scene.add(floor);
    this.scene.add(new THREE.GridHelper(16, 32, 0x8a9484, 0xa3ad9c));
    this.figures = new Map(); // avatar id -> Figure
  }

  resize() {
    const c = this.renderer.domElement, w = c.clientWidth, h = c.clientHeight;
    if (c.width !== Math.floor(w * this.renderer.getPixelRatio()) || this.camera.aspect !== w / h) {
      this.renderer.setSize(w, h, false);
      this.camera.aspect = w / h;
      this.camera.updateProjectionMatrix();
    }
  }

  add(id, name, library) {
    this.remove(id);
    const fig = new Figure(name, library, this.figures.size);
    this.figures.set(id, fig);
    this.scene.add(fig.group);
    this.layout();
    return fig;
  }

  remove(id) {
    const fig = this.figures.get(id);
    if (!fig) return;
    this.scene.remove(fig.group);
    fig.dispose();
    this.figures.delete(id);
    this.layout();
  }

  clear() { for (const id of [...this.figures.keys()]) this.remove(id); }

  layout() {
    const n = this.figures.size;
    [...this.figures.values()].forEach((f, i) => { f.group.position.x = (i - (n - 1) / 2) * SPACING; });
  }

  render(serverNow) {
    this.resize();
    for (const f of this.figures.values()) f.update(serverNow);
    this.renderer.render(this.scene, this.camera);
  }

  // Where a figure's label goes on screen (CSS pixels), or null if behind.
  screenPos(fig) {
    const p = new THREE.Vector3();
    fig.head.getWorldPosition(p);
    p.y += 0.25;
    p.project(this.camera);
    if (p.z > 1) return null;
    const c = this.renderer.domElement;
    return { x: (p.x + 1) / 2 * c.clientWidth, y: (1 - p.y) / 2 * c.clientHeight };
  }
}

// The two hands by name, as lib/motion/av_trajectory.c finds them (Hand_L,
// LeftHand, L_Wrist, l_hand, ...), or null.
function findHands(bones) {
  const norm = (n) => n.toLowerCase().replace(/[^a-z0-9]/g, '');
  const pick = (aliases) => [...bones.values()].find((b) => aliases.some((a) => norm(b.name).endsWith(a)));
  const l = pick(['handl', 'lefthand', 'lwrist', 'lhand', 'leftwrist']);
  const r = pick(['handr', 'righthand', 'rwrist', 'rhand', 'rightwrist']);
  return l && r ? [l, r] : null;
}

const PALETTE = [0x3b6ea5, 0xa5523b, 0x4f8a3b, 0x8a3b8a, 0xa58a3b, 0x3b8a8a];

class Figure {
  constructor(name, lib, index) {
    this.name = name;
    this.lib = lib;
    this.events = []; // pending and current, by start_time
    this.current = null; // {segment, frame, start}
    this.previous = null; // pose snapshot to blend from: Map name -> Quaternion
    this.blendFrom = 0;
    this.group = new THREE.Group();
    const root = lib.skeleton.bones[0].clone();
    this.root = root;
    this.group.add(root);
    this.group.scale.setScalar(lib.unitScale);
    this.bones = new Map();
    root.traverse((b) => { if (b.name !== 'ENDSITE') this.bones.set(b.name, b); });
    this.rest = new Map([...this.bones].map(([n, b]) => [n, b.position.clone()]));
    this.material = new THREE.MeshStandardMaterial({ color: PALETTE[index % PALETTE.length], roughness: 0.6 });
    this.dressed(root);
  }

  // Capsules along every link, a sphere on the head; sizes in BVH units.
  dressed(root) {
    const up = new THREE.Vector3(0, 1, 0);
    const s = 1 / this.lib.unitScale / 100; // 1 cm in BVH units
    root.traverse((b) => {
      for (const child of b.children) {
        if (!child.isBone) continue;
        const off = child.position.clone(), len = off.length();
        if (len < 1e-6) continue;
        const r = (b.name.includes('Hand') || b.name.includes('Foot') ? 2.5 : 4.5) * s;
        const geo = new THREE.CapsuleGeometry(r, Math.max(len - 2 * r, 0.01), 4, 10);
        const m = new THREE.Mesh(geo, this.material);
        m.position.copy(off).multiplyScalar(0.5);
        m.quaternion.setFromUnitVectors(up, off.normalize());
        b.add(m);
      }
    });
    this.head = this.bones.get('Head') ?? root;
    const head = new THREE.Mesh(new THREE.SphereGeometry(11 * s, 20, 14), this.material);
    head.position.set(0, 9 * s, 0);
    this.head.add(head);
  }

  dispose() {
    this.group.traverse((o) => o.geometry?.dispose());
    this.material.dispose();
  }

  push(ev) {
    this.events.push(ev);
    this.events.sort((a, b) => a.start - b.start);
  }

  // The event playing now (latest start <= now), older ones dropped.
  advance(now) {
    let i = -1;
    for (let k = 0; k < this.events.length; k++) if (this.events[k].start <= now) i = k;
    if (i < 0) return;
    const ev = this.events[i];
    this.events.splice(0, i + 1);
    if (this.current) {
      this.previous = this.snapshot();
      this.blendFrom = now;
    }
    this.current = ev;
    this.transitions = (this.transitions ?? 0) + 1;
  }

  snapshot() {
    return new Map([...this.bones].map(([n, b]) => [n, [b.quaternion.clone(), b.position.clone()]]));
  }

  update(now) {
    this.advance(now);
    if (!this.current) return;
    const seg = this.lib.segments[this.current.segment];
    if (!seg) return;
    const clip = this.lib.clips[seg.clip];
    const f = Math.min(seg.first + this.current.frame + (now - this.current.start) * this.lib.fps / 1e6,
      seg.last, clip.frames - 1);
    const f0 = Math.floor(f), f1 = Math.min(f0 + 1, clip.frames - 1), a = f - f0;
    const w = this.previous ? Math.min(1, (now - this.blendFrom) / (BLEND_S * 1e6)) : 1;
    if (w >= 1) this.previous = null;
    const qa = new THREE.Quaternion(), qb = new THREE.Quaternion();
    for (const [name, bone] of this.bones) {
      const q = clip.quats.get(name);
      if (q) {
        qa.fromArray(q, f0 * 4);
        qb.fromArray(q, f1 * 4);
        bone.quaternion.slerpQuaternions(qa, qb, a);
      }
      const p = clip.positions.get(name);
      if (p) { /* the root's travel, and joints whose bone slides (ZEGGS shoulders) */
        bone.position.set(p[f0 * 3] + (p[f1 * 3] - p[f0 * 3]) * a,
          p[f0 * 3 + 1] + (p[f1 * 3 + 1] - p[f0 * 3 + 1]) * a,
          p[f0 * 3 + 2] + (p[f1 * 3 + 2] - p[f0 * 3 + 2]) * a);
      }
      const prev = this.previous?.get(name);
      if (prev) {
        bone.quaternion.copy(qa.copy(prev[0]).slerp(bone.quaternion, w));
        bone.position.lerpVectors(prev[1], bone.position, w);
      }
    }
  }

  // The hands' mean speed (m/s) since the last call, the root's horizontal
  // travel taken out (as av_coupling.h measures it); null on the first call
  // or without two hands.
  handSpeed(now) {
    if (this.hands === undefined) this.hands = findHands(this.bones);
    if (!this.hands) return null;
    this.group.updateMatrixWorld(true);
    const root = new THREE.Vector3(), cur = [];
    this.root.getWorldPosition(root);
    for (const h of this.hands) {
      const p = new THREE.Vector3();
      h.getWorldPosition(p);
      cur.push(p.sub(new THREE.Vector3(root.x, 0, root.z)));
    }
    const prev = this.lastHands, dt = (now - (this.lastHandsAt ?? now)) / 1e6;
    this.lastHands = cur;
    this.lastHandsAt = now;
    if (!prev || !(dt > 0)) return null;
    return (cur[0].distanceTo(prev[0]) + cur[1].distanceTo(prev[1])) / 2 / dt;
  }

  // A number that changes whenever the pose does (for tests and the panel).
  poseSignature() {
    let s = 0, k = 1;
    for (const b of this.bones.values()) s += (k++) * (b.quaternion.x + 2 * b.quaternion.y + 3 * b.quaternion.z);
    return s;
  }
}
