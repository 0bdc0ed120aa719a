// A small ring of decoded frames around the playhead: the next frames in
// playback order are fetched and decoded before they are due, so playing does
// not wait on the network or the GLB parser, and frames far behind are
// disposed so that a long take does not fill the GPU.
import { MeshBasicMaterial } from 'three';

export function disposeScene(root) {
  root.traverse((node) => {
    if (node.geometry) node.geometry.dispose();
    const materials = Array.isArray(node.material) ? node.material : [node.material];
    for (const m of materials) {
      if (!m) continue;
      if (m.map) m.map.dispose();
      m.dispose();
    }
  });
}

// Captured colours (a texture atlas, vertex colours) are shown as they are,
// like the CPU rasterizer's albedo render; only colourless meshes get lit.
export function toUnlit(root) {
  root.traverse((node) => {
    if (!node.isMesh) return;
    const hasColours = !!node.geometry.getAttribute('color');
    const old = node.material;
    if (!old.map && !hasColours) return;
    node.material = new MeshBasicMaterial({
      map: old.map, color: old.color, vertexColors: hasColours, side: old.side,
    });
    old.dispose();
  });
}

export class FrameCache {
  // loader: a GLTFLoader; base: URL of the result folder ending in '/'.
  constructor(loader, base, { ahead = 10, behind = 2, parallel = 3 } = {}) {
    this.loader = loader;
    this.base = base;
    this.ahead = ahead;
    this.behind = behind;
    this.parallel = parallel;
    this.frames = [];
    this.entries = new Map(); // index -> {state, scene, started, retryAt}
    this.loading = 0;
    this.decodeMs = [];
  }

  setFrames(frames) {
    this.frames = frames;
  }

  ready(i) {
    const e = this.entries.get(i);
    return e && e.state === 'ready' ? e.scene : null;
  }

  // Starts loading frame i unless it is loaded, loading, or failed recently
  // (a growing folder may list a frame whose file is still being renamed in).
  ensure(i) {
    if (i < 0 || i >= this.frames.length) return;
    const existing = this.entries.get(i);
    if (existing && (existing.state !== 'error' || performance.now() < existing.retryAt)) return;
    if (this.loading >= this.parallel) return;
    const entry = { state: 'loading', scene: null, started: performance.now() };
    this.entries.set(i, entry);
    this.loading++;
    const url = this.base + this.frames[i].file;
    fetch(url, { cache: 'no-store' })
      .then((r) => {
        if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
        return r.arrayBuffer();
      })
      .then((buffer) => this.loader.parseAsync(buffer, url.slice(0, url.lastIndexOf('/') + 1)))
      .then((gltf) => {
        toUnlit(gltf.scene);
        this.decodeMs.push(performance.now() - entry.started);
        if (this.entries.get(i) !== entry) {
          disposeScene(gltf.scene); // evicted while loading
          return;
        }
        entry.state = 'ready';
        entry.scene = gltf.scene;
        entry.scene.userData.frameIndex = i;
      })
      .catch((error) => {
        entry.state = 'error';
        entry.error = String(error);
        entry.retryAt = performance.now() + 1000;
      })
      .finally(() => {
        this.loading--;
      });
  }

  // The frames to hold for playhead i: i itself, `ahead` frames in the play
  // direction (wrapping round when looping), `behind` on the other side.
  window(i, direction, loop) {
    const n = this.frames.length;
    const wanted = [];
    const step = direction < 0 ? -1 : 1;
    for (let k = 0; k <= this.ahead; k++) {
      let j = i + step * k;
      if (loop) j = ((j % n) + n) % n;
      if (j >= 0 && j < n && !wanted.includes(j)) wanted.push(j);
    }
    for (let k = 1; k <= this.behind; k++) {
      const j = i - step * k;
      if (j >= 0 && j < n && !wanted.includes(j)) wanted.push(j);
    }
    return wanted;
  }

  // Keeps the ring around playhead i: loads the missing frames nearest first
  // and disposes of those outside it (except `keep`, the frame on screen).
  update(i, direction, loop, keep) {
    this.keepOnly(this.window(i, direction, loop), [keep]);
  }

  // The same for several playheads on one sequence (instances of a scene):
  // the union of their rings, each one's nearest frames first.
  updateMany(heads, keep) {
    const windows = heads.map((i) => this.window(i, 1, true));
    const wanted = [];
    const longest = Math.max(0, ...windows.map((w) => w.length));
    for (let k = 0; k < longest; k++) {
      for (const w of windows) if (k < w.length && !wanted.includes(w[k])) wanted.push(w[k]);
    }
    this.keepOnly(wanted, keep);
  }

  keepOnly(wanted, keep) {
    for (const j of wanted) this.ensure(j);
    for (const [j, e] of this.entries) {
      if (keep.includes(j) || wanted.includes(j)) continue;
      if (e.scene) disposeScene(e.scene);
      this.entries.delete(j);
    }
  }

  decodedCount() {
    let n = 0;
    for (const e of this.entries.values()) if (e.state === 'ready') n++;
    return n;
  }
}
