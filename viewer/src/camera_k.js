// The rig's cameras in three.js: pose and projection built from calib.json's
// K, R, t so that the picture from "camera k" lines up with that camera's
// image, and the Z-up studio frame placed in three's Y-up world.
//
// OpenCV model (DESIGN.md): x_cam = R X + t, x right, y down, z forward;
// pixel = K (x/z, y/z) with pixel centres at integers. three.js cameras look
// down -z with y up, and WebGL puts pixel centres at +0.5, hence the flips
// and the half-pixel shifts below. Lens distortion is not modelled: a
// straight-line projection cannot bend lines, so far from the image centre a
// wide-angle camera's real picture differs by the distortion (a few pixels).
import { Matrix4, PerspectiveCamera, Vector3 } from 'three';

// Studio (Z up) -> three.js world (Y up): the same -90 degree turn about x
// that the GLB writer puts over every frame's mesh.
export const THREE_FROM_STUDIO = new Matrix4().makeRotationX(-Math.PI / 2);

// Where the camera's image lands in a canvas: scaled to fit, centred
// (letterboxed), so the whole image is visible with its aspect kept.
export function imageRectInCanvas(width, height, canvasWidth, canvasHeight) {
  const scale = Math.min(canvasWidth / width, canvasHeight / height);
  return {
    scale,
    x: (canvasWidth - scale * width) / 2,
    y: (canvasHeight - scale * height) / 2,
  };
}

// The projection matrix of a camera with intrinsics K (3x3 nested array) and
// image size width x height, drawn into a canvasWidth x canvasHeight canvas.
export function projectionFromK(K, width, height, canvasWidth, canvasHeight, near, far) {
  const [[fx, skew, cx], [, fy, cy]] = K;
  const { scale, x, y } = imageRectInCanvas(width, height, canvasWidth, canvasHeight);
  const a = (2 * scale) / canvasWidth;
  const b = (2 * scale) / canvasHeight;
  // NDC of the principal point: pixel centre cx sits at canvas x + scale*(cx+0.5).
  const px = (2 * (x + scale * (cx + 0.5))) / canvasWidth - 1;
  const py = 1 - (2 * (y + scale * (cy + 0.5))) / canvasHeight;
  return new Matrix4().set(
    a * fx, -a * skew, -px, 0,
    0, b * fy, -py, 0,
    0, 0, -(far + near) / (far - near), (-2 * far * near) / (far - near),
    0, 0, -1, 0,
  );
}

// Camera-to-studio transform of a three.js camera (looking down -z, y up)
// sitting where calib.json's R, t put the real one.
export function studioFromCamera(R, t) {
  // Camera centre C = -R^T t; the rows of R are the camera's axes in the
  // world, and three's camera axes are OpenCV's (x, -y, -z).
  const c = [0, 1, 2].map((i) => -(R[0][i] * t[0] + R[1][i] * t[1] + R[2][i] * t[2]));
  return new Matrix4().set(
    R[0][0], -R[1][0], -R[2][0], c[0],
    R[0][1], -R[1][1], -R[2][1], c[1],
    R[0][2], -R[1][2], -R[2][2], c[2],
    0, 0, 0, 1,
  );
}

// A three.js camera in the Y-up world equivalent to the rig camera `cam`
// ({K, R, t, width, height} as in sequence.json) for a canvas of the given
// size. updateProjectionMatrix() would replace the K projection with a
// symmetric one: call setKProjection again on resize instead.
export function makeRigCamera(cam, canvasWidth, canvasHeight, near = 0.05, far = 200) {
  const camera = new PerspectiveCamera();
  const world = THREE_FROM_STUDIO.clone().multiply(studioFromCamera(cam.R, cam.t));
  world.decompose(camera.position, camera.quaternion, camera.scale);
  camera.near = near;
  camera.far = far;
  camera.userData.rig = cam;
  setKProjection(camera, canvasWidth, canvasHeight);
  camera.updateMatrixWorld(true);
  return camera;
}

export function setKProjection(camera, canvasWidth, canvasHeight) {
  const cam = camera.userData.rig;
  camera.projectionMatrix.copy(
    projectionFromK(cam.K, cam.width, cam.height, canvasWidth, canvasHeight, camera.near,
      camera.far),
  );
  camera.projectionMatrixInverse.copy(camera.projectionMatrix).invert();
}

// OpenCV projection of a studio point (for tests): pixel [u, v] or null
// behind the camera.
export function projectStudioPoint(cam, X) {
  const { K, R, t } = cam;
  const p = [0, 1, 2].map((i) => R[i][0] * X[0] + R[i][1] * X[1] + R[i][2] * X[2] + t[i]);
  if (p[2] <= 0) return null;
  const x = p[0] / p[2];
  const y = p[1] / p[2];
  return [K[0][0] * x + K[0][1] * y + K[0][2], K[1][1] * y + K[1][2]];
}

// The camera centre in studio coordinates.
export function cameraCentre(cam) {
  const { R, t } = cam;
  return new Vector3(
    ...[0, 1, 2].map((i) => -(R[0][i] * t[0] + R[1][i] * t[1] + R[2][i] * t[2])),
  );
}
