// Writes RESULT_DIR/sequence.json from the one `studio4d run` wrote (kept
// aside by browser_test.sh as FULL_SEQUENCE_JSON), with only its first
// MAX_FRAMES frames (a run still writing) or with all of them: the browser
// test starts the viewer on 2 of the 4 frames and adds the rest while it plays.
// Written to a temporary file and renamed, so the server never serves half a
// file. The bbox stays the whole run's (only the orbit centre uses it).
// Usage: node make_sequence.mjs FULL_SEQUENCE_JSON RESULT_DIR [MAX_FRAMES]
import { readFileSync, renameSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';

const [fullPath, resultDir, maxFramesText] = process.argv.slice(2);
if (!resultDir) {
  console.error('usage: node make_sequence.mjs FULL_SEQUENCE_JSON RESULT_DIR [MAX_FRAMES]');
  process.exit(2);
}
const sequence = JSON.parse(readFileSync(fullPath, 'utf8'));
if (sequence.format !== 'studio4d-sequence' || !Array.isArray(sequence.frames)) {
  console.error(`${fullPath}: not a studio4d-sequence`);
  process.exit(1);
}
if (maxFramesText) sequence.frames = sequence.frames.slice(0, Number(maxFramesText));
const out = join(resultDir, 'sequence.json');
writeFileSync(`${out}.tmp`, JSON.stringify(sequence, null, 1));
renameSync(`${out}.tmp`, out);
console.log(`wrote ${out} (${sequence.frames.length} frames, ${sequence.cameras.length} cameras)`);
