// The rig drawn as frusta: one pyramid per camera from its centre to its
// image corners at a fixed depth, with a tick on the image's top edge, in
// studio coordinates (the caller puts them under the Z-up -> Y-up turn).
import {
  BufferGeometry, Color, Float32BufferAttribute, Group, LineBasicMaterial, LineSegments,
} from 'three';

// Studio point at depth `depth` along the ray through pixel (u, v),
// ignoring distortion like the rest of the viewer.
function pixelToStudio(cam, u, v, depth) {
  const [[fx, skew, cx], [, fy, cy]] = cam.K;
  const y = (v - cy) / fy;
  const x = (u - cx - skew * y) / fx;
  const p = [x * depth - cam.t[0], y * depth - cam.t[1], depth - cam.t[2]];
  const R = cam.R;
  // X = R^T (p - t)
  return [0, 1, 2].map((i) => R[0][i] * p[0] + R[1][i] * p[1] + R[2][i] * p[2]);
}

export function buildFrustum(cam, depth, color) {
  const w = cam.width - 0.5;
  const h = cam.height - 0.5;
  const c = pixelToStudio(cam, cam.K[0][2], cam.K[1][2], 0);
  const corners = [[-0.5, -0.5], [w, -0.5], [w, h], [-0.5, h]].map(([u, v]) =>
    pixelToStudio(cam, u, v, depth));
  const top = pixelToStudio(cam, (w - 0.5) / 2, -0.5 - 0.12 * cam.height, depth);
  const segments = [];
  for (let k = 0; k < 4; k++) {
    segments.push(c, corners[k], corners[k], corners[(k + 1) % 4]);
  }
  segments.push(corners[0], top, top, corners[1]);
  const geometry = new BufferGeometry();
  geometry.setAttribute('position', new Float32BufferAttribute(segments.flat(), 3));
  const lines = new LineSegments(geometry, new LineBasicMaterial({ color }));
  lines.name = cam.name;
  return lines;
}

export function buildRig(cameras, depth) {
  const group = new Group();
  group.name = 'rig';
  for (const cam of cameras) group.add(buildFrustum(cam, depth, 0x4fc3f7));
  return group;
}

// The floor: a grid of `size` metres with 1 m cells, centred on the studio
// origin. Drawn as short segments rather than one line per row, because
// software renderers (SwiftShader) drop a whole line that crosses the near
// plane, which a grid seen from inside the rig always has.
export function buildFloor(size, color = 0x50565f, axisColor = 0x9aa0a8) {
  const half = size / 2;
  const positions = [];
  const colors = [];
  const step = 0.5;
  const add = (a, b, c) => {
    positions.push(...a, ...b);
    colors.push(...c, ...c);
  };
  for (let k = -half; k <= half + 1e-9; k += 1) {
    // Color() turns the sRGB hex into three's linear working space.
    const c = new Color(k === 0 ? axisColor : color).toArray();
    for (let s = -half; s < half - 1e-9; s += step) {
      add([k, s, 0], [k, s + step, 0], c);
      add([s, k, 0], [s + step, k, 0], c);
    }
  }
  const geometry = new BufferGeometry();
  geometry.setAttribute('position', new Float32BufferAttribute(positions, 3));
  geometry.setAttribute('color', new Float32BufferAttribute(colors, 3));
  const lines = new LineSegments(geometry, new LineBasicMaterial({ vertexColors: true }));
  lines.name = 'floor';
  return lines;
}
