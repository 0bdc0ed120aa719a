// Writes RESULT/sequence.json for a result folder made by `studio4d
// reconstruct` (meshes/NNNNNN.glb) from the capture's calib and fps, in the
// format `studio4d run` writes (docs/viewer.md), so the viewer's tests do not
// depend on `run`. Usage: node make_sequence.mjs CALIB_JSON FPS RESULT_DIR
// [MAX_FRAMES] (only the first MAX_FRAMES meshes: a run still writing).
import { readFileSync, readdirSync, statSync, writeFileSync, renameSync } from 'node:fs';
import { join } from 'node:path';

const [calibPath, fpsText, resultDir, maxFramesText] = process.argv.slice(2);
if (!resultDir) {
  console.error('usage: node make_sequence.mjs CALIB_JSON FPS RESULT_DIR');
  process.exit(2);
}
const fps = Number(fpsText);
const calib = JSON.parse(readFileSync(calibPath, 'utf8'));

// POSITION min/max from a GLB's JSON chunk: the bounds the writer stores in
// studio coordinates (the node's frame).
function glbBounds(file) {
  const bytes = readFileSync(file);
  const jsonLength = bytes.readUInt32LE(12);
  const gltf = JSON.parse(bytes.subarray(20, 20 + jsonLength).toString('utf8'));
  const min = [Infinity, Infinity, Infinity];
  const max = [-Infinity, -Infinity, -Infinity];
  for (const mesh of gltf.meshes) {
    for (const primitive of mesh.primitives) {
      const accessor = gltf.accessors[primitive.attributes.POSITION];
      for (let i = 0; i < 3; i++) {
        min[i] = Math.min(min[i], accessor.min[i]);
        max[i] = Math.max(max[i], accessor.max[i]);
      }
    }
  }
  return { min, max };
}

const meshes = join(resultDir, 'meshes');
const files = readdirSync(meshes).filter((f) => /^\d{6}\.glb$/.test(f)).sort()
  .slice(0, maxFramesText ? Number(maxFramesText) : undefined);
const bbox = { min: [Infinity, Infinity, Infinity], max: [-Infinity, -Infinity, -Infinity] };
const frames = files.map((f) => {
  const index = Number(f.slice(0, 6));
  const b = glbBounds(join(meshes, f));
  for (let i = 0; i < 3; i++) {
    bbox.min[i] = Math.min(bbox.min[i], b.min[i]);
    bbox.max[i] = Math.max(bbox.max[i], b.max[i]);
  }
  return { index, time: index / fps, file: `meshes/${f}`, bytes: statSync(join(meshes, f)).size };
});
const sequence = {
  format: 'studio4d-sequence',
  version: 1,
  fps,
  units: 'm',
  up: 'z',
  frames,
  bbox,
  cameras: calib.cameras.map(({ name, width, height, K, dist, R, t }) => ({
    name, width, height, K, dist, R, t,
  })),
  report: 'report.html',
};
const out = join(resultDir, 'sequence.json');
writeFileSync(`${out}.tmp`, JSON.stringify(sequence, null, 1));
renameSync(`${out}.tmp`, out);
console.log(`wrote ${out} (${frames.length} frames, ${sequence.cameras.length} cameras)`);
