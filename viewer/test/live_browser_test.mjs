// Drives the viewer against `studio4d live --port` in headless Chromium
// (Debian's /usr/bin/chromium through playwright-core): the page finds the
// live stream by itself, shows models one after the other (new frame
// indices), and the model is drawn (pixels that are not the background).
// Usage: node live_browser_test.mjs URL OUT_DIR
import { chromium } from 'playwright-core';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const [url, outDir] = process.argv.slice(2);
const BG = [255, 0, 255];
const BG_HEX = BG.map((x) => x.toString(16).padStart(2, '0')).join('');
const failures = [];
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
  viewport: { width: 640, height: 400 },
});
try {
  const page = context.pages()[0] || (await context.newPage());
  page.setDefaultTimeout(90000);
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await page.goto(`${url}?bg=${BG_HEX}&aa=0&grid=0&rig=0&ui=0`);
  await page.evaluate(() => window.studio4d.ready);
  check(await page.evaluate(() => window.studio4d.live() !== null), 'viewer is in live mode');
  check(await page.locator('#play').isDisabled(), 'no timeline controls in live mode');
  await page.waitForFunction(() => (window.studio4d.live()?.received ?? 0) >= 1);
  const first = await page.evaluate(() => window.studio4d.live());
  await page.waitForFunction((n) => window.studio4d.live().received >= n, first.received + 4);
  const later = await page.evaluate(() => window.studio4d.live());
  check(later.shown.sequence > first.shown.sequence,
    `models keep coming: model ${first.shown.sequence} then ${later.shown.sequence}`);
  const counter = await page.locator('#counter').textContent();
  check(/^live: frame \d+/.test(counter), `counter says live: "${counter}"`);
  const shot = await page.screenshot({ type: 'png' });
  writeFileSync(join(outDir, 'live_view.png'), shot);
  // Pixels that are not the background: the model is on screen.
  const drawn = await page.evaluate(async ([png, bg]) => {
    const bytes = Uint8Array.from(atob(png), (ch) => ch.charCodeAt(0));
    const bitmap = await createImageBitmap(new Blob([bytes]));
    const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    const g = canvas.getContext('2d');
    g.drawImage(bitmap, 0, 0);
    const data = g.getImageData(0, 0, bitmap.width, bitmap.height).data;
    let n = 0;
    for (let i = 0; i < data.length; i += 4) {
      if (Math.max(Math.abs(data[i] - bg[0]), Math.abs(data[i + 1] - bg[1]),
        Math.abs(data[i + 2] - bg[2])) > 10) n++;
    }
    return n / (data.length / 4);
  }, [shot.toString('base64'), BG]);
  check(drawn > 0.002, `model drawn: ${(100 * drawn).toFixed(2)}% of the pixels`);
  const st = await page.evaluate(() => window.studio4d.live());
  const decode = st.decodeMs.reduce((a, b) => a + b, 0) / Math.max(1, st.decodeMs.length);
  console.log(`figure: ${st.received} models received, ${st.skipped} skipped, mean fetch+decode ${decode.toFixed(1)} ms`);
  check(errors.length === 0, `no page errors${errors.length ? ': ' + errors.join('; ') : ''}`);
} finally {
  await context.close();
  rmSync(profile, { recursive: true, force: true });
}
if (failures.length) {
  console.log(`live_browser_test: ${failures.length} failed`);
  process.exit(1);
}
console.log('live_browser_test: all passed');
