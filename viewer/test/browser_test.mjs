// Drives the viewer in headless Chromium (Debian's /usr/bin/chromium through
// playwright-core; no browser download): loads a result, plays, scrubs,
// steps, switches to camera k, screenshots it and compares it with the CPU
// rasterizer's render of the same textured frame from the same camera (the
// silhouette, and the colours on the actor); measures dropped frames while
// playing. Prints one "figure:" line per measurement.
// Usage: node browser_test.mjs URL CAMERA FRAME MASK_PNG MASK_WITH_DISTORTION_PNG
//        COLOUR_PNG OUT_DIR FULL_SEQUENCE_JSON RESULT_DIR
//        (the last two to grow sequence.json while the viewer plays)
import { chromium } from 'playwright-core';
import { spawnSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const [url, cameraName, frameText, maskPath, maskDistPath, colourPath, outDir, fullSequencePath,
  resultDir] = process.argv.slice(2);
const frame = Number(frameText);
const MIN_IOU = 0.95;
// Mean absolute colour difference (8-bit levels, mean of R, G, B) between the
// camera-k screenshot and `studio4d render --no-distortion` of the same
// textured frame, over the pixels both call the actor, eroded by ERODE px
// (the border, where a pixel is partly background, skipped). Measured on the 2-core
// development machine (Chromium 156, SwiftShader): 1.92 levels (R 2.58,
// G 1.63, B 1.54) over 587 of 1187 px; what remains is texture filtering
// (three.js's trilinear mipmaps, as the GLB's sampler asks, against the
// rasterizer's bilinear lookup in the full-size atlas). The viewer draws
// textured meshes unlit (MeshBasicMaterial, viewer/src/frames.js), as the
// rasterizer does.
const MAX_COLOUR_DIFF = 3;
const ERODE = 2;
// The viewer's background (?bg=), magenta.
const BG = [255, 0, 255];
const BG_HEX = BG.map((x) => x.toString(16).padStart(2, '0')).join('');
const failures = [];
const t0 = performance.now();
const elapsed = () => ((performance.now() - t0) / 1000).toFixed(1);
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
}

const profile = mkdtempSync(join(tmpdir(), 'studio4d-chromium-'));
const context = await chromium.launchPersistentContext(profile, {
  executablePath: '/usr/bin/chromium',
  headless: true,
  args: ['--headless=new', '--no-sandbox', '--enable-unsafe-swiftshader',
    '--use-angle=swiftshader', '--disable-gpu-sandbox', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--no-first-run'],
  viewport: { width: 960, height: 540 },
});
try {
  const page = context.pages()[0] || (await context.newPage());
  // Software WebGL on a loaded 2-core machine can take a while to start:
  // these checks are about what is drawn, not how fast.
  page.setDefaultTimeout(90000);
  page.setDefaultNavigationTimeout(90000);
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  const requests = [];
  page.on('request', (r) => requests.push(r.url()));

  // A magenta background (no actor's colour; the textured actor has
  // near-black parts) and no antialiasing: the silhouette is then simply the
  // pixels that are not magenta, comparable with the rasterizer's coverage mask.
  await page.goto(`${url}?bg=${BG_HEX}&aa=0`);
  await page.evaluate(() => window.studio4d.ready);
  const s0 = await page.evaluate(() => window.studio4d.state());
  check(s0.frames === 2, `sequence loaded: ${s0.frames} frames at ${s0.fps} fps`);
  const cameras = await page.locator('#camera option').count();
  check(cameras > 1, `camera menu lists ${cameras - 1} rig cameras`);
  check(await page.locator('#report').isVisible(), 'report.html link shown');
  await page.evaluate(() => window.studio4d.whenShown(0));
  check(/frame 0 \//.test(await page.locator('#counter').textContent()), 'frame counter shows frame 0');
  writeFileSync(join(outDir, 'viewer_free.png'), await page.screenshot({ type: 'png' }));

  // A run still writing: sequence.json grows while the viewer plays, and the
  // viewer picks the new frames up by itself.
  await page.click('#play');
  const grow = spawnSync(process.execPath, [join(dirname(fileURLToPath(import.meta.url)),
    'make_sequence.mjs'), fullSequencePath, resultDir], { encoding: 'utf8' });
  check(grow.status === 0, `sequence.json rewritten with all frames ${grow.stderr || ''}`);
  const grown = await page.waitForFunction(() => window.studio4d.state().frames >= 4,
    null, { timeout: 10000 }).then(() => true, () => false);
  check(grown, 'viewer picked up the frames added while playing');
  await page.click('#play');

  // Play with the default ring, then with a ring smaller than the sequence so
  // that frames are fetched and decoded while playing (streaming).
  async function playFor(seconds) {
    await page.evaluate(() => window.studio4d.resetStats());
    await page.click('#play');
    await page.waitForTimeout(seconds * 1000);
    await page.click('#play');
    return page.evaluate(() => window.studio4d.stats());
  }
  for (const [label, query] of [['default ring', ''], ['ring of 2 ahead, 0 behind', '&ahead=2&behind=0']]) {
    if (query) {
      await page.goto(`${url}?bg=${BG_HEX}&aa=0${query}`);
      await page.evaluate(() => window.studio4d.ready);
      await page.evaluate(() => window.studio4d.whenShown(0));
    }
    // Measure playing, not the first load: start with the ring filled.
    await page.waitForFunction(() => window.studio4d.state().decoded >= 3, null, { timeout: 15000 });
    const st = await playFor(3);
    const decode = st.decodeMs.length ? st.decodeMs.reduce((a, b) => a + b) / st.decodeMs.length : 0;
    console.log(`figure: dropped frames (${label}): ${st.dropped} of ${st.due} due in ` +
      `${st.seconds.toFixed(1)} s (${st.droppedNotDecoded} not decoded in time, ` +
      `${st.droppedSlowDraw} skipped by slow drawing; ${st.draws} draws = ` +
      `${(st.draws / st.seconds).toFixed(0)} Hz; ${st.decodeMs.length} GLB loads, ` +
      `mean fetch+decode ${decode.toFixed(1)} ms)`);
    // That it played is checked; how fast is a figure, not a check: on a
    // shared 2-core machine the frames due in 3 s vary with the load.
    check(st.due > 0 && st.shown > 0 && st.shown <= st.due,
      `played (${label}): ${st.due} frames due, ${st.shown} shown`);
    // The default ring holds a short sequence whole once played through; the
    // small ring refetches every frame each loop, which on software WebGL and
    // a busy CPU is slower than 25 fps: reported, not asserted.
    if (!query) {
      check(st.droppedNotDecoded <= 0.05 * st.due, `(${label}) at most 5% dropped for want of decoding`);
    }
  }

  // Scrub with the timeline, step with the buttons.
  await page.locator('#timeline').fill('1');
  await page.evaluate(() => window.studio4d.whenShown(1));
  check((await page.evaluate(() => window.studio4d.state())).shown === 1, 'timeline scrub to frame 1');
  await page.click('#step-forward');
  await page.evaluate(() => window.studio4d.whenShown(2));
  await page.click('#step-back');
  const back = await page.evaluate(() => window.studio4d.whenShown(1).then(() => window.studio4d.state()));
  check(back.shown === 1 && !back.playing, 'step forward then back: frame 1, paused');

  // Camera k: the viewport at the camera's resolution, UI, floor and rig
  // hidden, so that the screenshot is that camera's picture pixel for pixel.
  const cam = await page.evaluate((name) => {
    return fetch('result/sequence.json').then((r) => r.json())
      .then((s) => ({ index: s.cameras.findIndex((c) => c.name === name), cam: s.cameras.find((c) => c.name === name) }));
  }, cameraName);
  await page.uncheck('#grid');
  await page.uncheck('#rig');
  await page.selectOption('#camera', String(cam.index));
  await page.locator('#timeline').fill(String(frame));
  await page.evaluate((f) => window.studio4d.whenShown(f), frame);
  await page.setViewportSize({ width: cam.cam.width, height: cam.cam.height });
  await page.keyboard.press('h');
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const view = await page.evaluate(() => window.studio4d.state());
  check(view.view === cam.index && view.shown === frame, `viewing frame ${frame} from ${cameraName}`);
  const shot = await page.screenshot({ type: 'png' });
  writeFileSync(join(outDir, `viewer_${cameraName}.png`), shot);

  // Silhouette IoU and colour difference, computed in the page (it decodes
  // PNGs for free). The viewer's actor: pixels off the background by more than
  // 10 levels (no antialiasing, so each pixel is background or mesh).
  async function compare(maskFile, colourFile) {
    const base64 = (f) => (f ? readFileSync(f).toString('base64') : null);
    return page.evaluate(async ([a, b, c, bg, erode]) => {
      const decode = async (data) => {
        const bitmap = await createImageBitmap(new Blob([Uint8Array.from(atob(data), (ch) => ch.charCodeAt(0))]));
        const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
        const g = canvas.getContext('2d');
        g.drawImage(bitmap, 0, 0);
        return g.getImageData(0, 0, bitmap.width, bitmap.height);
      };
      const [viewer, mask] = [await decode(a), await decode(b)];
      const colour = c ? await decode(c) : null;
      for (const other of colour ? [mask, colour] : [mask]) {
        if (viewer.width !== other.width || viewer.height !== other.height) {
          return { error: `sizes differ: ${viewer.width}x${viewer.height} vs ${other.width}x${other.height}` };
        }
      }
      const { width: w, height: h } = viewer;
      const n = w * h;
      const v = viewer.data, m = mask.data;
      const both = new Uint8Array(n);
      let nBoth = 0, either = 0, inViewer = 0, inMask = 0;
      for (let p = 0, i = 0; p < n; p++, i += 4) {
        const isV = Math.max(Math.abs(v[i] - bg[0]), Math.abs(v[i + 1] - bg[1]),
          Math.abs(v[i + 2] - bg[2])) > 10;
        const isM = m[i] > 127;
        both[p] = isV && isM;
        nBoth += isV && isM;
        either += isV || isM;
        inViewer += isV;
        inMask += isM;
      }
      const result = { iou: either ? nBoth / either : 0, inViewer, inMask };
      if (!colour) return result;
      // Erode the common silhouette by `erode` px (a square), so that the
      // border, where one picture's pixel is half background, is skipped.
      let core = both;
      for (const [dx, dy] of [[1, 0], [0, 1]]) {
        const next = new Uint8Array(n);
        for (let y = 0; y < h; y++) {
          for (let x = 0; x < w; x++) {
            let keep = 1;
            for (let k = -erode; k <= erode && keep; k++) {
              const xx = x + k * dx, yy = y + k * dy;
              keep = xx >= 0 && yy >= 0 && xx < w && yy < h && core[yy * w + xx];
            }
            next[y * w + x] = keep;
          }
        }
        core = next;
      }
      const cpu = colour.data;
      const sum = [0, 0, 0];
      const histogram = new Uint32Array(256);
      let count = 0;
      for (let p = 0, i = 0; p < n; p++, i += 4) {
        if (!core[p]) continue;
        let pixel = 0;
        for (let ch = 0; ch < 3; ch++) {
          const d = Math.abs(v[i + ch] - cpu[i + ch]);
          sum[ch] += d;
          pixel += d;
        }
        histogram[Math.round(pixel / 3)]++;
        count++;
      }
      const percentile = (q) => {
        let seen = 0;
        for (let k = 0; k < 256; k++) {
          seen += histogram[k];
          if (seen >= q * count) return k;
        }
        return 255;
      };
      const perChannel = sum.map((x) => (count ? x / count : Infinity));
      return {
        ...result, compared: count, perChannel,
        mean: (perChannel[0] + perChannel[1] + perChannel[2]) / 3, p95: percentile(0.95),
      };
    }, [shot.toString('base64'), base64(maskFile), base64(colourFile), BG, ERODE]);
  }
  const pinhole = await compare(maskPath, colourPath);
  check(!pinhole.error && pinhole.iou >= MIN_IOU,
    `camera-view silhouette vs CPU render (pinhole): IoU ${pinhole.iou?.toFixed(4)} >= ${MIN_IOU}` +
    ` (${pinhole.inViewer} vs ${pinhole.inMask} px)${pinhole.error ? ` ${pinhole.error}` : ''}`);
  console.log(`figure: silhouette IoU, viewer camera ${cameraName} frame ${frame} vs rasterizer without distortion: ${pinhole.iou?.toFixed(4)}`);
  check(!pinhole.error && pinhole.compared > 0.3 * pinhole.inMask && pinhole.mean <= MAX_COLOUR_DIFF,
    `camera-view colours vs CPU render (pinhole): mean |difference| ${pinhole.mean?.toFixed(2)} ` +
    `<= ${MAX_COLOUR_DIFF} levels over ${pinhole.compared} of ${pinhole.inMask} px`);
  console.log(`figure: mean absolute colour difference on the actor (eroded ${ERODE} px, ` +
    `${pinhole.compared} px), viewer vs rasterizer without distortion: ${pinhole.mean?.toFixed(2)} ` +
    `levels (R, G, B ${pinhole.perChannel?.map((x) => x.toFixed(2)).join(', ')}; ` +
    `95th percentile of a pixel's mean ${pinhole.p95})`);
  if (maskDistPath) {
    const real = await compare(maskDistPath);
    console.log(`figure: silhouette IoU vs rasterizer with the lens distortion (which the viewer ignores): ${real.iou?.toFixed(4)}`);
  }
  // A mixed-reality scene: three instances of the result at time offsets of
  // 0, 1 and 2 frames, side by side, must show three different frames.
  writeFileSync(join(resultDir, 'scene.json'), JSON.stringify({
    format: 'studio4d-scene', version: 1,
    environment: { floor: true, sky: ['#5b86c5', '#e6edf5'] },
    instances: [0, 1, 2].map((k) => ({
      name: `actor ${k}`, sequence: '.', position: [1.2 * (k - 1), 0, 0], time_offset: k / 25,
    })),
  }));
  await page.setViewportSize({ width: 960, height: 540 });
  await page.goto(`${url}?scene=result/scene.json`);
  await page.evaluate(() => window.studio4d.ready);
  const placed = await page.waitForFunction(
    () => window.studio4d.sceneState().every((i) => i.frame >= 0), null, { timeout: 10000 },
  ).then(() => true, () => false);
  const instances = await page.evaluate(() => window.studio4d.sceneState());
  const frames = instances.map((i) => i.frame);
  check(placed && new Set(frames).size === 3,
    `scene: three instances show three different frames (${frames.join(', ')})`);
  writeFileSync(join(outDir, 'viewer_scene.png'), await page.screenshot({ type: 'png' }));
  await page.click('#play');
  await page.waitForTimeout(500);
  await page.click('#play');
  // Paused: once every instance's frame is decoded they differ again.
  await page.waitForFunction(
    () => new Set(window.studio4d.sceneState().map((i) => i.frame)).size === 3, null,
    { timeout: 5000 },
  ).catch(() => {});
  const later = (await page.evaluate(() => window.studio4d.sceneState())).map((i) => i.frame);
  check(new Set(later).size === 3, `scene: still three different frames after playing (${later.join(', ')})`);

  // The run's report.html, as a person opens it from the viewer's link: it
  // draws (the rig and the timing plots are inline SVG with a size), lists
  // every frame, and needs nothing from the network.
  await page.setViewportSize({ width: 1000, height: 1400 });
  await page.goto(`${url}result/report.html`);
  const report = await page.evaluate(() => ({
    svgs: [...document.querySelectorAll('svg')].map((e) => {
      const r = e.getBoundingClientRect();
      return r.width * r.height;
    }),
    rows: document.querySelectorAll('table tr').length,
    title: document.querySelector('h1')?.textContent,
  }));
  check(report.title === 'studio4d run report' && report.svgs.length >= 2 &&
    report.svgs.every((a) => a > 10000) && report.rows > 4,
  `report.html renders: ${report.svgs.length} drawings, ${report.rows} table rows`);
  writeFileSync(join(outDir, 'report.png'), await page.screenshot({ type: 'png', fullPage: true }));
  await page.goto(url);  // back to the viewer for the checks below
  await page.evaluate(() => window.studio4d.ready);

  // The same scene exported by `studio4d compose --animated`: three.js's own
  // glTF loader must read it, with one animation track per time step.
  const glb = join(resultDir, 'scene_animated.glb');
  const compose = spawnSync(process.env.STUDIO4D,
    ['compose', join(resultDir, 'scene.json'), '--animated', '--out', glb], { encoding: 'utf8' });
  check(compose.status === 0, `studio4d compose --animated ${compose.stderr.trim()}`);
  const loaded = await page.evaluate(async () => {
    const gltf = await window.studio4d.three.loader.loadAsync('result/scene_animated.glb');
    let meshes = 0;
    gltf.scene.traverse((o) => { meshes += o.isMesh ? 1 : 0; });
    const [clip] = gltf.animations;
    return { clips: gltf.animations.length, tracks: clip?.tracks.length, duration: clip?.duration, meshes };
  });
  check(loaded.clips === 1 && loaded.tracks === 4 && loaded.meshes === 3 * 4 + 1 &&
    Math.abs(loaded.duration - 4 / 25) < 1e-6,
  `three.js loads the animated export: ${JSON.stringify(loaded)}`);

  // GLTFLoader hands a GLB's embedded JPEG atlas to the image decoder as a
  // blob: URL of the page's own origin: in memory, not a request elsewhere.
  const origin = new URL(url).origin;
  const offline = requests.filter((r) => !r.startsWith(`${origin}/`) && !r.startsWith(`blob:${origin}/`));
  check(offline.length === 0, `no requests beyond the studio4d server (${offline.length}` +
    `${offline.length ? `: ${offline.slice(0, 3).join(', ')}` : ''})`);
  check(errors.length === 0, `no page errors${errors.length ? `: ${errors.join('; ')}` : ''}`);
} finally {
  await context.close();
  rmSync(profile, { recursive: true, force: true });
}
console.log(`browser test: ${elapsed()} s, ${failures.length} failures`);
process.exit(failures.length ? 1 : 0);
