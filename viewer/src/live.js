// Live mode: the models `studio4d live` makes, shown as they arrive. The
// server holds the newest few; each request waits for one newer than the
// last we drew (a long poll), so a viewer that decodes slower than the
// studio reconstructs skips models instead of falling behind.
import { disposeScene, toUnlit } from './frames.js';

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

export class LiveStream {
  // onFrame({index, sequence, scene}) is called for each model in order;
  // onStatus(text) when the connection or the stream changes.
  constructor(loader, { onFrame, onStatus }) {
    this.loader = loader;
    this.onFrame = onFrame;
    this.onStatus = onStatus;
    this.after = 0;
    this.received = 0;
    this.skipped = 0; // published but never fetched: newer ones came first
    this.ended = false;
    this.decodeMs = [];
  }

  async run() {
    for (;;) {
      let response;
      try {
        response = await fetch(`live/next?after=${this.after}`, { cache: 'no-store' });
      } catch (error) {
        this.onStatus('live: no connection to the studio; retrying');
        await sleep(1000);
        continue;
      }
      if (response.status === 204) continue; // nothing new yet: ask again
      if (response.status === 410) {
        this.ended = true;
        this.onStatus('live: the stream has ended; showing its last model');
        return;
      }
      if (!response.ok) {
        this.onStatus(`live: HTTP ${response.status}; retrying`);
        await sleep(1000);
        continue;
      }
      const sequence = Number(response.headers.get('X-Studio4d-Sequence'));
      const index = Number(response.headers.get('X-Studio4d-Frame'));
      const started = performance.now();
      const buffer = await response.arrayBuffer();
      let gltf;
      try {
        gltf = await this.loader.parseAsync(buffer, '');
      } catch (error) {
        this.onStatus(`live: model ${index} unreadable: ${error.message || error}`);
        this.after = sequence;
        continue;
      }
      toUnlit(gltf.scene);
      this.decodeMs.push(performance.now() - started);
      if (this.decodeMs.length > 100) this.decodeMs.shift();
      if (this.after > 0) this.skipped += Math.max(0, sequence - this.after - 1);
      this.after = sequence;
      this.received++;
      this.onFrame({ index, sequence, scene: gltf.scene });
    }
  }
}

export { disposeScene };
