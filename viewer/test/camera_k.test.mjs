// Unit tests of the K-based cameras: a studio point drawn by three.js from
// "camera k" lands on the pixel where OpenCV's model puts it, for square and
// letterboxed canvases and with skew. Run by ctest as viewer/camera_k_test.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { Matrix4, Vector3 } from 'three';
import {
  THREE_FROM_STUDIO, imageRectInCanvas, makeRigCamera, projectStudioPoint, cameraCentre,
} from '../src/camera_k.js';

// A camera 4 m from the origin looking at it, tilted, with an off-centre
// principal point, as calib.json would hold it.
function rigCamera(skew = 0) {
  const centre = new Vector3(3, -2.5, 1.6);
  const forward = new Vector3().sub(centre).add(new Vector3(0.1, 0.2, 0.9)).normalize();
  const right = new Vector3().crossVectors(forward, new Vector3(0, 0, 1)).normalize();
  const down = new Vector3().crossVectors(forward, right);
  const R = [right.toArray(), down.toArray(), forward.toArray()];
  const t = [0, 1, 2].map((i) => -(R[i][0] * centre.x + R[i][1] * centre.y + R[i][2] * centre.z));
  return {
    name: 'cam03', width: 406, height: 309,
    K: [[420.5, skew, 210.25], [0, 418.0, 150.75], [0, 0, 1]],
    dist: [0, 0, 0, 0, 0], R, t,
  };
}

// Pixel (OpenCV convention) where three.js draws studio point X.
function drawnPixel(cam, X, canvasWidth, canvasHeight) {
  const camera = makeRigCamera(cam, canvasWidth, canvasHeight);
  const p = new Vector3(...X).applyMatrix4(THREE_FROM_STUDIO).project(camera);
  // NDC -> canvas pixels (top-left origin), then canvas -> image pixel centres.
  const canvasX = ((p.x + 1) / 2) * canvasWidth;
  const canvasY = ((1 - p.y) / 2) * canvasHeight;
  const rect = imageRectInCanvas(cam.width, cam.height, canvasWidth, canvasHeight);
  return [(canvasX - rect.x) / rect.scale - 0.5, (canvasY - rect.y) / rect.scale - 0.5];
}

const points = [[0, 0, 1], [0.4, -0.3, 0.2], [-0.5, 0.6, 1.8], [0.2, 0.1, 0]];

for (const [label, w, h] of [['same size', 406, 309], ['wide canvas', 1280, 640],
  ['tall canvas', 500, 900]]) {
  test(`projection matches OpenCV (${label})`, () => {
    for (const skew of [0, 1.5]) {
      const cam = rigCamera(skew);
      for (const X of points) {
        const expected = projectStudioPoint(cam, X);
        const got = drawnPixel(cam, X, w, h);
        assert.ok(Math.abs(got[0] - expected[0]) < 1e-6, `${X}: u ${got[0]} vs ${expected[0]}`);
        assert.ok(Math.abs(got[1] - expected[1]) < 1e-6, `${X}: v ${got[1]} vs ${expected[1]}`);
      }
    }
  });
}

test('camera sits at the calibrated centre, in the Y-up world', () => {
  const cam = rigCamera();
  const camera = makeRigCamera(cam, 406, 309);
  const expected = cameraCentre(cam).applyMatrix4(THREE_FROM_STUDIO);
  assert.ok(camera.position.distanceTo(expected) < 1e-9);
  // Studio z (up) is three's y: the centre 1.6 m above the floor has y = 1.6.
  assert.ok(Math.abs(camera.position.y - 1.6) < 1e-9);
});

test('points in front get depth in (-1, 1), behind the camera are culled', () => {
  const cam = rigCamera();
  const camera = makeRigCamera(cam, 406, 309);
  const front = new Vector3(0, 0, 1).applyMatrix4(THREE_FROM_STUDIO).project(camera);
  assert.ok(front.z > -1 && front.z < 1);
  const behind = cameraCentre(cam).multiplyScalar(2);
  assert.equal(projectStudioPoint(cam, behind.toArray()), null);
  const m = new Matrix4().multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse);
  const clip = behind.applyMatrix4(THREE_FROM_STUDIO);
  const w = m.elements[3] * clip.x + m.elements[7] * clip.y + m.elements[11] * clip.z +
    m.elements[15];
  assert.ok(w < 0, 'behind the camera has negative clip w');
});
