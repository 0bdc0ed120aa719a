// studio4d viewer: plays a result folder's 4D sequence (sequence.json and one
// GLB per frame, served by `studio4d view` under result/) at its fps, from a
// free viewpoint (orbit / fly) or from any camera of the rig. docs/viewer.md
// has the controls, the URL parameters and the sequence.json format.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import {
  THREE_FROM_STUDIO, imageRectInCanvas, makeRigCamera, setKProjection,
} from './camera_k.js';
import { FrameCache } from './frames.js';
import { LiveStream, disposeScene } from './live.js';
import { buildFloor, buildRig } from './rig.js';
import { ScenePlayer } from './scene.js';

const params = new URLSearchParams(location.search);
const base = params.get('result') || 'result/';
// ?scene=result/scene.json plays a mixed-reality scene instead of one result.
const sceneUrl = params.get('scene');
let player = null;
const $ = (id) => document.getElementById(id);
const ui = {
  play: $('play'), back: $('step-back'), forward: $('step-forward'), timeline: $('timeline'),
  speed: $('speed'), loop: $('loop'), camera: $('camera'), grid: $('grid'), rig: $('rig'),
  counter: $('counter'), fps: $('fps'), status: $('status'), report: $('report'),
};
if (params.get('ui') === '0') document.body.classList.add('no-ui');
if (params.get('grid') === '0') ui.grid.checked = false;
if (params.get('rig') === '0') ui.rig.checked = false;

function setStatus(text) {
  ui.status.textContent = text;
}

// --- scene ---------------------------------------------------------------
const renderer = new THREE.WebGLRenderer({ antialias: params.get('aa') !== '0' });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
$('view').appendChild(renderer.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color(`#${params.get('bg') || '20242a'}`);
// Everything given in studio coordinates (the rig) goes under the same
// Z-up -> Y-up turn that each GLB carries over its mesh.
const studio = new THREE.Group();
studio.rotation.x = -Math.PI / 2; // = THREE_FROM_STUDIO
scene.add(studio);
scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.6));
const headlight = new THREE.DirectionalLight(0xffffff, 1.6);
scene.add(headlight, headlight.target);
let grid = buildFloor(8);
studio.add(grid);
let rigGroup = null;

const orbitCamera = new THREE.PerspectiveCamera(45, window.innerWidth / window.innerHeight, 0.05, 200);
const controls = new OrbitControls(orbitCamera, renderer.domElement);
controls.enableDamping = false;
let rigCamera = null; // the camera-k view, or null in the free view

const loader = new GLTFLoader();
// Ring size: ?ahead=N&behind=M (frames decoded ahead of / kept behind the
// playhead), e.g. to check streaming on a sequence shorter than the ring.
const cache = new FrameCache(loader, base, {
  ahead: Number(params.get('ahead') ?? 10),
  behind: Number(params.get('behind') ?? 2),
});

// --- sequence ------------------------------------------------------------
let seq = null;
let fps = 25;
const state = { playing: false, time: 0, speed: 1, loop: true, shown: -1, view: -1 };
let currentScene = null;
const stats = {};
function resetStats() {
  Object.assign(stats, {
    due: 0, shown: 0, droppedNotDecoded: 0, droppedSlowDraw: 0, stallTicks: 0, draws: 0,
    lastDue: -1, lastDueShown: false, started: performance.now(),
  });
}
resetStats();

const frameCount = () => (seq ? seq.frames.length : 0);
// Live (sequence.json says "live": true): models come from live/next as the
// studio makes them; there is no timeline.
let live = null;
let liveShown = null; // {index, sequence} of the model on screen

function startLive() {
  document.body.classList.add('live');
  for (const control of [ui.play, ui.back, ui.forward, ui.timeline, ui.speed, ui.loop]) {
    control.disabled = true;
  }
  setStatus('live: waiting for the first model');
  live = new LiveStream(loader, {
    onFrame: ({ index, sequence, scene: model }) => {
      if (currentScene) {
        scene.remove(currentScene);
        disposeScene(currentScene);
      }
      scene.add(model);
      currentScene = model;
      liveShown = { index, sequence };
      if (live.received === 1) setStatus('');
    },
    onStatus: setStatus,
  });
  live.run();
}
const frameAt = (time) => Math.max(0, Math.min(frameCount() - 1, Math.floor(time * fps + 1e-6)));

async function fetchSequence() {
  const url = `${base}sequence.json`;
  const response = await fetch(url, { cache: 'no-store' });
  if (!response.ok) {
    throw new Error(`cannot read ${url} (HTTP ${response.status}): is this a result folder ` +
      'written by studio4d run?');
  }
  const data = await response.json();
  if (data.format !== 'studio4d-sequence' || data.version !== 1) {
    throw new Error(`${url}: not a studio4d-sequence version 1 file`);
  }
  data.frames = [...(data.frames || [])].sort((a, b) => a.index - b.index);
  data.cameras = data.cameras || [];
  return data;
}

function bboxCentre() {
  const b = seq.bbox;
  const c = b ? [0, 1, 2].map((i) => (b.min[i] + b.max[i]) / 2) : [0, 0, 1];
  return new THREE.Vector3(...c).applyMatrix4(THREE_FROM_STUDIO);
}

function setupScene() {
  fps = seq.fps > 0 ? seq.fps : 25;
  cache.setFrames(seq.frames);
  const centre = bboxCentre();
  // Frusta sized to the rig, the floor to cover it.
  let radius = 2.5;
  for (const cam of seq.cameras) {
    const R = cam.R;
    const c = [0, 1].map((i) => -(R[0][i] * cam.t[0] + R[1][i] * cam.t[1] + R[2][i] * cam.t[2]));
    radius = Math.max(radius, Math.hypot(c[0], c[1]));
  }
  if (player) {
    for (const instance of player.instances) {
      const p = instance.group.parent.position;
      radius = Math.max(radius, Math.hypot(p.x, p.y) + 1.5);
    }
  }
  if (rigGroup) studio.remove(rigGroup);
  rigGroup = buildRig(seq.cameras, 0.12 * radius);
  studio.add(rigGroup);
  // A 1 m grid a metre beyond the cameras.
  const size = 2 * Math.ceil(radius + 1);
  studio.remove(grid);
  grid.geometry.dispose();
  grid = buildFloor(size);
  studio.add(grid);
  for (const [k, cam] of seq.cameras.entries()) {
    const option = document.createElement('option');
    option.value = String(k);
    option.textContent = `camera ${cam.name} (${cam.width}x${cam.height})`;
    ui.camera.appendChild(option);
  }
  // Start in front of the actor (studio -y), a little above, far enough to
  // see it whole with the cameras nearest it.
  orbitCamera.position.copy(centre)
    .add(new THREE.Vector3(0, 0.45, 1).normalize().multiplyScalar(Math.max(3, 1.4 * radius)));
  controls.target.copy(centre);
  controls.update();
  updateTimeline();
  if (seq.report) {
    fetch(base + seq.report, { method: 'HEAD', cache: 'no-store' }).then((r) => {
      if (!r.ok) return;
      ui.report.href = base + seq.report;
      ui.report.hidden = false;
    }).catch(() => {});
  }
}

function updateTimeline() {
  ui.timeline.max = String(Math.max(0, frameCount() - 1));
}

// A run may still be writing: frames appear as sequence.json grows. Polled
// while playing near the end, paused at the end, or while there is nothing.
let lastRefresh = 0;
let refreshing = false;
function maybeRefresh(now, want) {
  if (player) return; // a scene's sequences are finished takes
  const n = frameCount();
  const nearEnd = state.playing ? (n - want) / fps < 3 : want >= n - 1;
  if (refreshing || now - lastRefresh < 2000 || !(n === 0 || nearEnd)) return;
  lastRefresh = now;
  refreshing = true;
  fetchSequence().then((fresh) => {
    if (fresh.frames.length !== seq.frames.length) {
      seq.frames = fresh.frames;
      cache.setFrames(seq.frames);
      updateTimeline();
      setStatus('');
    }
  }).catch(() => {}).finally(() => {
    refreshing = false;
  });
}

// --- playback ------------------------------------------------------------
function play() {
  if (frameCount() === 0) return;
  if (!state.loop && frameAt(state.time) >= frameCount() - 1) state.time = 0;
  state.playing = true;
  stats.lastDue = -1;
  ui.play.innerHTML = '&#x23F8;';
}
function pause() {
  state.playing = false;
  ui.play.innerHTML = '&#x25B6;';
}
function seek(i) {
  const n = frameCount();
  if (n === 0) return;
  state.time = (((i % n) + n) % n) / fps;
}
function step(delta) {
  pause();
  seek(frameAt(state.time) + delta);
}

function advance(dt) {
  state.time += dt * state.speed;
  const duration = frameCount() / fps;
  if (state.time < duration) return;
  if (state.loop) {
    state.time %= duration;
  } else {
    state.time = (frameCount() - 1) / fps;
    pause();
  }
}

// Dropped frames: a frame whose turn came and went without being drawn,
// either because it was not decoded yet or because drawing is slower than
// the sequence's fps (frames skipped between two draws).
function countDue(want) {
  if (want === stats.lastDue) return;
  const n = frameCount();
  if (stats.lastDue >= 0) {
    if (!stats.lastDueShown) stats.droppedNotDecoded++;
    const skipped = (((want - stats.lastDue - 1) % n) + n) % n;
    stats.droppedSlowDraw += skipped;
    stats.due += skipped;
  }
  stats.due++;
  stats.lastDue = want;
  stats.lastDueShown = false;
}

function show(i, frameScene) {
  if (currentScene !== frameScene) {
    if (currentScene) scene.remove(currentScene);
    scene.add(frameScene);
    currentScene = frameScene;
    if (state.playing) stats.shown++;
  }
  state.shown = i;
  if (i === stats.lastDue) stats.lastDueShown = true;
}

// --- views ---------------------------------------------------------------
function canvasSize() {
  return [window.innerWidth, window.innerHeight];
}

function setView(k) {
  state.view = k;
  ui.camera.value = k >= 0 ? String(k) : '';
  if (k >= 0 && seq && seq.cameras[k]) {
    rigCamera = makeRigCamera(seq.cameras[k], ...canvasSize());
    controls.enabled = false;
  } else {
    state.view = -1;
    rigCamera = null;
    controls.enabled = true;
  }
  if (rigGroup) {
    // Hide the frustum we are looking out of; it would frame the picture.
    for (const child of rigGroup.children) child.visible = !rigCamera || child.name !== seq.cameras[k].name;
  }
}

// Leaving a camera view by dragging or zooming starts the free view where
// that camera is, looking where it looked.
function leaveRigView() {
  if (!rigCamera) return;
  orbitCamera.position.copy(rigCamera.position);
  orbitCamera.quaternion.copy(rigCamera.quaternion);
  const forward = new THREE.Vector3(0, 0, -1).applyQuaternion(rigCamera.quaternion);
  const distance = Math.max(0.5, rigCamera.position.distanceTo(bboxCentre()));
  controls.target.copy(rigCamera.position).addScaledVector(forward, distance);
  setView(-1);
  controls.update();
}
// Capture phase: runs before OrbitControls' own listener, so the same drag
// already moves the free camera.
renderer.domElement.addEventListener('pointerdown', leaveRigView, { capture: true });
renderer.domElement.addEventListener('wheel', leaveRigView, { capture: true });

// Fly: WASD along the view, Q/E down/up, Shift faster; moves the orbit
// target with the camera so orbiting continues around what is ahead.
const keys = new Set();
function fly(dt) {
  if (keys.size === 0) return;
  const speed = (keys.has('shift') ? 4 : 1.5) * dt;
  const forward = new THREE.Vector3();
  orbitCamera.getWorldDirection(forward);
  const right = new THREE.Vector3().crossVectors(forward, orbitCamera.up).normalize();
  const move = new THREE.Vector3();
  if (keys.has('w')) move.add(forward);
  if (keys.has('s')) move.sub(forward);
  if (keys.has('d')) move.add(right);
  if (keys.has('a')) move.sub(right);
  if (keys.has('e')) move.y += 1;
  if (keys.has('q')) move.y -= 1;
  if (move.lengthSq() === 0) return;
  leaveRigView();
  move.normalize().multiplyScalar(speed);
  orbitCamera.position.add(move);
  controls.target.add(move);
}

// --- UI ------------------------------------------------------------------
ui.play.addEventListener('click', () => (state.playing ? pause() : play()));
ui.back.addEventListener('click', () => step(-1));
ui.forward.addEventListener('click', () => step(1));
for (const b of [ui.play, ui.back, ui.forward]) b.addEventListener('click', () => b.blur());
let scrubbing = false;
ui.timeline.addEventListener('pointerdown', () => (scrubbing = true));
window.addEventListener('pointerup', () => (scrubbing = false));
ui.timeline.addEventListener('input', () => seek(Number(ui.timeline.value)));
ui.speed.addEventListener('change', () => (state.speed = Number(ui.speed.value)));
ui.loop.addEventListener('change', () => (state.loop = ui.loop.checked));
ui.camera.addEventListener('change', () => {
  setView(ui.camera.value === '' ? -1 : Number(ui.camera.value));
  ui.camera.blur();
});
window.addEventListener('keydown', (e) => {
  if (e.target instanceof HTMLInputElement && e.target.type !== 'checkbox' && e.target !== ui.timeline) return;
  const key = e.key.toLowerCase();
  if (key === ' ') {
    state.playing ? pause() : play();
  } else if (key === 'arrowleft') {
    step(-1);
  } else if (key === 'arrowright') {
    step(1);
  } else if (key === 'home') {
    pause();
    seek(0);
  } else if (key === 'h') {
    document.body.classList.toggle('no-ui');
  } else if (key === 'c' && seq && seq.cameras.length) {
    setView((state.view + 1) % seq.cameras.length);
  } else if (key === '0' || key === 'escape') {
    leaveRigView();
  } else if (/^[1-9]$/.test(key) && seq && Number(key) <= seq.cameras.length) {
    setView(Number(key) - 1);
  } else if ('wasdqe'.includes(key) || key === 'shift') {
    keys.add(key);
  } else {
    return;
  }
  e.preventDefault();
});
window.addEventListener('keyup', (e) => keys.delete(e.key.toLowerCase()));
window.addEventListener('blur', () => keys.clear());

window.addEventListener('resize', () => {
  const [w, h] = canvasSize();
  renderer.setSize(w, h);
  orbitCamera.aspect = w / h;
  orbitCamera.updateProjectionMatrix();
  if (rigCamera) setKProjection(rigCamera, w, h);
});

// --- loop ----------------------------------------------------------------
const drawTimes = [];
let lastNow = null;
const shownWaiters = [];

function updateLabels() {
  if (live) {
    ui.counter.textContent = liveShown
      ? `live: frame ${liveShown.index} (model ${liveShown.sequence}, ${live.skipped} skipped)`
      : 'live: waiting';
  }
  const n = frameCount();
  if (n > 0) {
    const i = Math.max(0, state.shown);
    ui.counter.textContent = `frame ${seq.frames[i].index} / ${seq.frames[n - 1].index}  ` +
      `${(i / fps).toFixed(2)} s`;
    if (!scrubbing) ui.timeline.value = String(i);
  }
  const hz = drawTimes.length > 1
    ? (1000 * (drawTimes.length - 1)) / (drawTimes[drawTimes.length - 1] - drawTimes[0]) : 0;
  ui.fps.textContent = `${fps} fps x${state.speed}, drawing at ${hz.toFixed(0)} Hz`;
}

function tick(now) {
  requestAnimationFrame(tick);
  const dt = lastNow === null ? 0 : Math.min(0.25, (now - lastNow) / 1000);
  lastNow = now;
  drawTimes.push(now);
  if (drawTimes.length > 30) drawTimes.shift();
  fly(dt);
  const n = frameCount();
  if (n > 0) {
    if (state.playing) advance(dt);
    const want = frameAt(state.time);
    if (player) {
      player.update(state.time);
      state.shown = want;
    } else {
      if (state.playing) countDue(want);
      const ready = cache.ready(want);
      if (ready) show(want, ready);
      else if (state.playing) stats.stallTicks++;
      cache.update(want, 1, state.loop, state.shown);
    }
    for (let k = shownWaiters.length - 1; k >= 0; k--) {
      if (shownWaiters[k].index === state.shown) shownWaiters.splice(k, 1)[0].resolve();
    }
  }
  if (!live) maybeRefresh(now, frameAt(state.time));
  const camera = rigCamera || orbitCamera;
  headlight.position.copy(camera.position);
  const forward = new THREE.Vector3();
  camera.getWorldDirection(forward);
  headlight.target.position.copy(camera.position).add(forward);
  grid.visible = ui.grid.checked;
  if (rigGroup) rigGroup.visible = ui.rig.checked;
  updateLabels();
  if (rigCamera) {
    // Only the camera's image area shows the scene; the bars around it say
    // where that camera's picture ends.
    const [w, h] = canvasSize();
    const cam = rigCamera.userData.rig;
    const r = imageRectInCanvas(cam.width, cam.height, w, h);
    renderer.setScissorTest(false);
    renderer.setClearColor(0x08090b);
    renderer.clear();
    renderer.setScissor(r.x, r.y, r.scale * cam.width, r.scale * cam.height);
    renderer.setScissorTest(true);
  } else {
    renderer.setScissorTest(false);
  }
  renderer.render(scene, camera);
  if (state.playing) stats.draws++;
}

// For scripts and the browser tests: the same actions as the controls, and
// what the player measured.
window.studio4d = {
  play, pause, seek, setView, resetStats,
  state: () => ({ ...state, frames: frameCount(), fps, decoded: cache.decodedCount() }),
  live: () => (live ? {
    received: live.received, skipped: live.skipped, ended: live.ended,
    shown: liveShown, decodeMs: [...live.decodeMs],
  } : null),
  stats: () => ({
    ...stats,
    dropped: stats.droppedNotDecoded + stats.droppedSlowDraw,
    seconds: (performance.now() - stats.started) / 1000,
    decodeMs: [...cache.decodeMs],
  }),
  // Resolves once frame i is on screen (after the next draw).
  sceneState: () => (player ? player.state() : null),
  whenShown: (i) => new Promise((resolve) => shownWaiters.push({ index: i, resolve })),
  ready: null,
  // The three.js objects, for poking at from the console.
  three: { THREE, scene, orbitCamera, controls, renderer, loader },
};

// A scene becomes a sequence of scene time steps at 25 fps, so the timeline,
// the counter and the controls work for both.
async function loadScene() {
  player = new ScenePlayer(loader, studio, scene);
  await player.load(sceneUrl);
  $('title').textContent = 'studio4d scene';
  const steps = Math.max(1, Math.round(player.duration * 25));
  return {
    fps: 25, frames: Array.from({ length: steps }, (_, i) => ({ index: i })), cameras: [],
    bbox: null,
  };
}

window.studio4d.ready = (sceneUrl ? loadScene() : fetchSequence()).then((data) => {
  seq = data;
  setupScene();
  const startCamera = params.get('camera');
  if (startCamera !== null) {
    const k = seq.cameras.findIndex((c) => c.name === startCamera);
    if (k >= 0) setView(k);
  }
  if (params.get('frame') !== null) seek(Number(params.get('frame')));
  if (seq.live) startLive();
  else if (frameCount() === 0) setStatus('no frames yet; waiting for the run to write some');
  requestAnimationFrame(tick);
}).catch((error) => {
  setStatus(String(error.message || error));
  throw error;
});
