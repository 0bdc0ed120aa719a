// Mixed-reality scenes: instances of one or more 4D sequences, each with its
// own placement, time offset and speed, in a virtual environment (floor, sky,
// optionally a glTF model). The scene file's format is in docs/viewer.md.
import * as THREE from 'three';
import { FrameCache } from './frames.js';

const DEG = Math.PI / 180;

async function fetchJson(url, what) {
  const response = await fetch(url, { cache: 'no-store' });
  if (!response.ok) throw new Error(`cannot read ${what} ${url} (HTTP ${response.status})`);
  return response.json();
}

// A sky: a vertical gradient from `top` to `horizon`, as the background.
function skyTexture(top, horizon) {
  const canvas = document.createElement('canvas');
  canvas.width = 2;
  canvas.height = 256;
  const g = canvas.getContext('2d');
  const gradient = g.createLinearGradient(0, 0, 0, 256);
  gradient.addColorStop(0, top);
  gradient.addColorStop(1, horizon);
  g.fillStyle = gradient;
  g.fillRect(0, 0, 2, 256);
  const texture = new THREE.CanvasTexture(canvas);
  texture.colorSpace = THREE.SRGBColorSpace;
  return texture;
}

export class ScenePlayer {
  // loader: GLTFLoader; studio: the Z-up group to put instances under;
  // scene: the three.js scene (for the background and an environment model).
  constructor(loader, studio, scene) {
    this.loader = loader;
    this.studio = studio;
    this.scene = scene;
    this.instances = [];
    this.sequences = new Map(); // URL -> {seq, cache, base}
    this.duration = 0;
  }

  async load(url) {
    const file = await fetchJson(url, 'scene');
    if (file.format !== 'studio4d-scene' || file.version !== 1) {
      throw new Error(`${url}: not a studio4d-scene version 1 file`);
    }
    const dir = url.slice(0, url.lastIndexOf('/') + 1);
    const env = file.environment || {};
    const sky = env.sky || ['#6f94c8', '#dfe7ef'];
    this.scene.background = skyTexture(sky[0], sky[1]);
    if (env.floor !== false) {
      const floor = new THREE.Mesh(new THREE.CircleGeometry(env.floor_radius || 15, 64),
        new THREE.MeshStandardMaterial({ color: env.floor_color || '#8c8a80', roughness: 1 }));
      floor.position.z = -0.002; // under the grid lines and the actors' feet
      this.studio.add(floor);
    }
    if (env.model) {
      // A glTF environment is Y-up like every glTF: straight into the scene.
      const gltf = await this.loader.loadAsync(dir + env.model);
      this.scene.add(gltf.scene);
    }
    for (const [k, spec] of (file.instances || []).entries()) {
      if (!spec.sequence) throw new Error(`${url}: instance ${k} names no "sequence"`);
      const base = new URL(spec.sequence.endsWith('/') ? spec.sequence : `${spec.sequence}/`,
        new URL(dir, location.href)).href;
      if (!this.sequences.has(base)) {
        const seq = await fetchJson(`${base}sequence.json`, `sequence of instance ${k}`);
        seq.frames = [...(seq.frames || [])].sort((a, b) => a.index - b.index);
        if (seq.frames.length === 0) throw new Error(`${base}sequence.json has no frames`);
        this.sequences.set(base, {
          seq, base, cache: new FrameCache(this.loader, base, { ahead: 6, behind: 0 }),
        });
        this.sequences.get(base).cache.setFrames(seq.frames);
      }
      const group = new THREE.Group();
      const [x, y, z] = spec.position || [0, 0, 0];
      group.position.set(x, y, z);
      group.rotation.z = (spec.rotation_deg || 0) * DEG;
      group.scale.setScalar(spec.scale || 1);
      // The GLBs carry the Z-up -> Y-up turn; under the Z-up studio group it
      // must be undone so the instance stands on the studio floor.
      const unturn = new THREE.Group();
      unturn.rotation.x = Math.PI / 2;
      group.add(unturn);
      this.studio.add(group);
      const source = this.sequences.get(base);
      const instance = {
        name: spec.name || `instance ${k}`, source, group: unturn, offset: spec.time_offset || 0,
        speed: spec.speed ?? 1, frame: -1, shown: null,
      };
      this.instances.push(instance);
      const fps = source.seq.fps || 25;
      this.duration = Math.max(this.duration, source.seq.frames.length / fps / Math.abs(instance.speed || 1));
    }
    if (this.instances.length === 0) throw new Error(`${url}: no instances`);
  }

  // Frame index of an instance at scene time t: its sequences loop.
  frameAt(instance, t) {
    const { seq } = instance.source;
    const n = seq.frames.length;
    const i = Math.floor(((t * instance.speed) + instance.offset) * (seq.fps || 25) + 1e-6);
    return ((i % n) + n) % n;
  }

  // Shows every instance's frame for scene time t (those decoded; the others
  // keep their last frame) and prefetches ahead. True when all are current.
  update(t) {
    let current = true;
    const heads = new Map();
    for (const instance of this.instances) {
      const i = this.frameAt(instance, t);
      if (!heads.has(instance.source)) heads.set(instance.source, { heads: [], keep: [] });
      heads.get(instance.source).heads.push(i);
      if (instance.frame !== -1) heads.get(instance.source).keep.push(instance.frame);
      const ready = instance.source.cache.ready(i);
      if (!ready) {
        current = false;
        continue;
      }
      if (instance.frame !== i || !instance.shown) {
        if (instance.shown) instance.group.remove(instance.shown);
        // A clone shares the geometry and materials with the cached frame, so
        // several instances of one sequence cost one decoded copy.
        instance.shown = ready.clone();
        instance.group.add(instance.shown);
        instance.frame = i;
      }
    }
    for (const [source, { heads: h, keep }] of heads) source.cache.updateMany(h, keep);
    return current;
  }

  state() {
    return this.instances.map((i) => ({ name: i.name, frame: i.frame, offset: i.offset, speed: i.speed }));
  }
}
