// The 3D scene of one run: multirotors with body axes and FOV cones, the target
// and its trail, the estimate with its covariance ellipsoid, measurement (or
// sight) rays. World frame as in cotrack: x, y horizontal, z up [m].

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { symmetricEigen3 } from './linalg.js';

/** FOV cone colour while the agent's camera sees the target (the browser test looks for it). */
export const IN_VIEW_COLOR = 0x00c853;
/** FOV cone colour otherwise. */
export const OUT_OF_VIEW_COLOR = 0x9aa0a6;
export const TARGET_COLOR = 0xff1744;
export const ESTIMATE_COLOR = 0x1e63d6;
/** One colour per agent (body, trail, rays); none close to IN_VIEW_COLOR. */
export const AGENT_COLORS = [0xff8f00, 0x8e24aa, 0x00acc1, 0x6d4c41, 0xd81b60, 0x3949ab, 0x7cb342, 0x546e7a];

const ARM = 0.25;  // arm length of the drawn multirotor [m], about twice the thesis quadrotor's so it reads at room scale

/** A one-pixel line material of `color`. */
function lineMaterial(color, opts = {}) { return new THREE.LineBasicMaterial({ color, ...opts }); }

/** A text label that always faces the camera. */
function label(text, color) {
  const canvas = document.createElement('canvas');
  canvas.width = 128; canvas.height = 64;
  const g = canvas.getContext('2d');
  g.font = 'bold 40px DejaVu Sans, sans-serif';
  g.fillStyle = `#${color.toString(16).padStart(6, '0')}`;
  g.textBaseline = 'middle';
  g.fillText(text, 8, 32);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(canvas), depthTest: false }));
  sprite.scale.set(0.4, 0.2, 1);
  return sprite;
}

/** Body axes x, y, z (red, dark green, blue) of length `len`. */
function bodyAxes(len) {
  const g = new THREE.Group();
  for (const [dir, color] of [[[1, 0, 0], 0xd32f2f], [[0, 1, 0], 0x2e7d32], [[0, 0, 1], 0x1565c0]]) {
    const geo = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3(...dir).multiplyScalar(len)]);
    g.add(new THREE.Line(geo, lineMaterial(color)));
  }
  return g;
}

/** A small X-configuration multirotor in its body frame, in `color`. */
function multirotor(color) {
  const g = new THREE.Group();
  const mat = new THREE.MeshLambertMaterial({ color });
  g.add(new THREE.Mesh(new THREE.BoxGeometry(0.08, 0.08, 0.035), mat));
  for (let i = 0; i < 4; ++i) {
    const a = Math.PI / 4 + i * Math.PI / 2;
    const arm = new THREE.Mesh(new THREE.CylinderGeometry(0.008, 0.008, ARM, 6), mat);
    arm.rotation.z = a - Math.PI / 2;  // cylinder axis (y) along the arm direction
    arm.position.set(Math.cos(a) * ARM / 2, Math.sin(a) * ARM / 2, 0);
    g.add(arm);
    const rotor = new THREE.Mesh(new THREE.RingGeometry(0.045, 0.06, 24), new THREE.MeshBasicMaterial({ color: 0x37474f, side: THREE.DoubleSide }));
    rotor.position.set(Math.cos(a) * ARM, Math.sin(a) * ARM, 0.02);
    g.add(rotor);
  }
  g.add(bodyAxes(0.3));
  return g;
}

/**
 * A camera's field-of-view cone in the body frame: apex at the camera centre,
 * axis along the optical axis (the examples' camera looks along body -z),
 * half angle `fovDeg`, `length` along the axis. The rim is an opaque tube in
 * the cone's flat colour so the in-view state is visible from any side.
 */
class FovCone {
  constructor(length) {
    this.group = new THREE.Group();
    this.length = length;
    this.fill = new THREE.MeshBasicMaterial({ color: OUT_OF_VIEW_COLOR, transparent: true, opacity: 0.1, side: THREE.DoubleSide, depthWrite: false });
    this.edge = new THREE.MeshBasicMaterial({ color: OUT_OF_VIEW_COLOR });
    this.fovDeg = NaN;
  }

  /** Rebuilds the cone for half angle `fovDeg` [deg] (only when it changed). */
  setFov(fovDeg) {
    if (fovDeg === this.fovDeg) return;
    this.fovDeg = fovDeg;
    this.group.clear();
    const L = this.length, r = L * Math.tan(fovDeg * Math.PI / 180);
    const cone = new THREE.ConeGeometry(1, 1, 64, 1, true).translate(0, -0.5, 0).rotateX(Math.PI / 2);
    const mesh = new THREE.Mesh(cone, this.fill);
    mesh.scale.set(r, r, L);
    this.group.add(mesh);
    const rim = new THREE.Mesh(new THREE.TorusGeometry(r, 0.022, 8, 96), this.edge);
    rim.position.z = -L;
    this.group.add(rim);
    for (let i = 0; i < 4; ++i) {  // four generators from the apex to the rim
      const a = i * Math.PI / 2;
      const end = new THREE.Vector3(r * Math.cos(a), r * Math.sin(a), -L);
      const tube = new THREE.Mesh(new THREE.CylinderGeometry(0.012, 0.012, end.length(), 6), this.edge);
      tube.position.copy(end).multiplyScalar(0.5);
      tube.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), end.clone().normalize());
      this.group.add(tube);
    }
  }

  /** Colours the cone by whether the camera sees the target. */
  setInView(inView) {
    const c = inView ? IN_VIEW_COLOR : OUT_OF_VIEW_COLOR;
    this.fill.color.setHex(c);
    this.edge.color.setHex(c);
    this.fill.opacity = inView ? 0.14 : 0.07;
  }
}

/** A polyline through all rows of a series, drawn up to the current row. */
function trail(points, color, opts) {
  const geo = new THREE.BufferGeometry();
  geo.setAttribute('position', new THREE.Float32BufferAttribute(points.flat(), 3));
  geo.setDrawRange(0, 0);
  return new THREE.Line(geo, lineMaterial(color, opts));
}

/** A ray drawn as a thin tube (WebGL lines are one pixel wide), its end points set per row. */
function segment(color, opacity) {
  const geo = new THREE.CylinderGeometry(0.012, 0.012, 1, 8).translate(0, 0.5, 0);  // from the origin along +y
  const ray = new THREE.Mesh(geo, new THREE.MeshBasicMaterial({ color, transparent: opacity < 1, opacity }));
  ray.visible = false;
  return ray;
}

const Y = new THREE.Vector3(0, 1, 0);
/** Stretches `ray` from point `a` to point `b` (hidden when they coincide). */
function setSegment(ray, a, b) {
  const from = new THREE.Vector3(...a), d = new THREE.Vector3(...b).sub(from);
  const length = d.length();
  ray.visible = length > 0 && Number.isFinite(length);
  if (!ray.visible) return;
  ray.position.copy(from);
  ray.quaternion.setFromUnitVectors(Y, d.divideScalar(length));
  ray.scale.set(1, length, 1);
}

/** The scene of one RunData, with its renderer and camera, drawn at any row. */
export class RunScene {
  constructor(container, run, { sigma = 3, magnify = 10 } = {}) {
    this.run = run;
    this.sigma = sigma;
    this.magnify = magnify;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio);
    this.renderer.setClearColor(0xf4f5f7);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    const sky = new THREE.HemisphereLight(0xffffff, 0x778899, 2.0);
    sky.position.set(0, 0, 1);  // z is up
    const sun = new THREE.DirectionalLight(0xffffff, 1.2);
    sun.position.set(2, -3, 5);
    this.scene.add(sky, sun);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.05, 500);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.build();
    this.resize(container);
  }

  /** Creates every object of the run once; show() only moves and recolours them. */
  build() {
    const run = this.run, n = run.rows;
    const pts = [];
    const agentPath = (k) => Array.from({ length: n }, (_, r) => run.vec3(`a${k}`, r));
    const targetPath = Array.from({ length: n }, (_, r) => run.target(r));
    for (let k = 0; k < run.agents; ++k) pts.push(...agentPath(k));
    if (run.agents > 0 || run.hasTarget) pts.push(...targetPath);
    const box = new THREE.Box3();
    for (const p of pts) if (p.every(Number.isFinite)) box.expandByPoint(new THREE.Vector3(...p));
    if (box.isEmpty()) box.set(new THREE.Vector3(-1, -1, 0), new THREE.Vector3(1, 1, 1));
    box.min.z = Math.min(box.min.z, 0);
    const centre = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3());
    const extent = Math.max(size.x, size.y, size.z, 2);  // of the whole run: the grid covers every position

    const grid = new THREE.GridHelper(Math.ceil(extent * 1.6 + 4), Math.ceil(extent * 1.6 + 4) * 2, 0xb0b6bf, 0xd6dae0);
    grid.rotation.x = Math.PI / 2;
    grid.position.set(Math.round(centre.x), Math.round(centre.y), 0);
    this.scene.add(grid);
    this.scene.add(bodyAxes(0.5));  // world axes at the origin

    // Agents.
    this.agents = [];
    const heights = [];
    for (let k = 0; k < run.agents; ++k) for (let r = 0; r < n; ++r) heights.push(run.value(`a${k}_z`, r));
    heights.sort((a, b) => a - b);
    // Cones drawn to 60 % of the agents' median height: long enough to show where
    // the camera looks, short enough not to cover the scene.
    const coneLength = Math.min(3, Math.max(0.4, 0.6 * (heights.length ? heights[heights.length >> 1] : 2)));
    for (let k = 0; k < run.agents; ++k) {
      const color = AGENT_COLORS[k % AGENT_COLORS.length];
      const body = new THREE.Group();
      body.add(multirotor(color));
      const cone = new FovCone(coneLength);
      body.add(cone.group);
      const tag = label(`a${k}`, color);
      this.scene.add(body, tag);
      const path = trail(agentPath(k), color, { transparent: true, opacity: 0.6 });
      const meas = segment(color, 1), sight = segment(color, 0.75);
      const dot = new THREE.Mesh(new THREE.SphereGeometry(0.025, 12, 8), new THREE.MeshBasicMaterial({ color }));
      this.scene.add(path, meas, sight, dot);
      this.agents.push({ body, cone, tag, path, meas, sight, dot });
    }

    // Target, estimate, covariance.
    // Unlit and drawn last, over the translucent cones: the target keeps one
    // flat colour wherever it is (the browser test finds it by that colour).
    this.target = new THREE.Mesh(new THREE.SphereGeometry(0.08, 20, 14),
      new THREE.MeshBasicMaterial({ color: TARGET_COLOR, depthTest: false, transparent: true }));
    this.target.renderOrder = 10;
    this.targetTrail = trail(targetPath, TARGET_COLOR);
    this.target.visible = this.targetTrail.visible = run.agents > 0 || run.hasTarget;
    this.scene.add(this.target, this.targetTrail);
    if (run.hasEstimate) {
      this.estimate = new THREE.Mesh(new THREE.SphereGeometry(0.035, 16, 10), new THREE.MeshLambertMaterial({ color: ESTIMATE_COLOR }));
      this.ellipsoid = new THREE.Mesh(new THREE.SphereGeometry(1, 32, 20),
        new THREE.MeshLambertMaterial({ color: ESTIMATE_COLOR, transparent: true, opacity: 0.3, depthWrite: false }));
      this.ellipsoid.matrixAutoUpdate = false;
      this.estimateTrail = trail(Array.from({ length: n }, (_, r) => run.vec3('est', r)), ESTIMATE_COLOR, { transparent: true, opacity: 0.7 });
      this.scene.add(this.estimate, this.ellipsoid, this.estimateTrail);
    }

    this.frame(0);
  }

  /** Points the camera at the agents and the target of row `r`, obliquely from the -y side. */
  frame(r) {
    const run = this.run;
    const box = new THREE.Box3().expandByPoint(new THREE.Vector3(...run.target(r)));
    for (let k = 0; k < run.agents; ++k) {
      const p = run.vec3(`a${k}`, r);
      if (p.every(Number.isFinite)) box.expandByPoint(new THREE.Vector3(...p));
    }
    box.min.z = Math.min(box.min.z, 0);
    const centre = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3());
    const extent = Math.max(size.x, size.y, size.z, 3);
    this.controls.target.copy(centre);
    this.camera.position.set(centre.x + 0.5 * extent + 0.8, centre.y - 1.25 * extent - 2, centre.z + 0.85 * extent + 1.4);
    this.controls.update();
  }

  /** Fits the renderer to its container. */
  resize(container) {
    const w = container.clientWidth || 800, h = container.clientHeight || 600;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  /** Moves everything to row `r` and renders. */
  show(r) {
    const run = this.run;
    const target = run.target(r);
    this.target.position.set(...target);
    this.targetTrail.geometry.setDrawRange(0, r + 1);
    for (let k = 0; k < run.agents; ++k) {
      const a = this.agents[k];
      const p = run.vec3(`a${k}`, r);
      const [w, x, y, z] = run.attitude(k, r);
      a.body.position.set(...p);
      a.body.quaternion.set(x, y, z, w).normalize();
      a.tag.position.set(p[0], p[1], p[2] + 0.25);
      a.cone.setFov(run.fov(k, r));
      a.cone.setInView(run.inView(k, r));
      a.path.geometry.setDrawRange(0, r + 1);
      const m = run.measurement(k, r);
      a.meas.visible = a.sight.visible = a.dot.visible = false;
      if (m) {
        setSegment(a.meas, p, m);
        a.dot.position.set(...m);
        a.dot.visible = true;
      } else if (!run.hasMeasurements && run.inView(k, r)) {
        setSegment(a.sight, p, target);  // no measurement columns: the camera-to-target ray while in view
      }
    }
    if (this.estimate) {
      const e = run.vec3('est', r);
      this.estimate.position.set(...e);
      this.estimateTrail.geometry.setDrawRange(0, r + 1);
      const P = run.covariance(r);
      this.ellipsoid.visible = !!P && P.flat().every(Number.isFinite);
      if (this.ellipsoid.visible) {
        const { values, vectors: V } = symmetricEigen3(P);
        const axes = [0, 1, 2].map((j) => new THREE.Vector3(V[0][j], V[1][j], V[2][j]));
        if (axes[0].clone().cross(axes[1]).dot(axes[2]) < 0) axes[2].negate();  // a rotation, not a reflection
        const k = this.sigma * this.magnify;
        const m = new THREE.Matrix4().makeBasis(...axes)
          .multiply(new THREE.Matrix4().makeScale(...values.map((l) => k * Math.sqrt(Math.max(l, 0)) + 1e-4)));
        m.setPosition(...e);
        this.ellipsoid.matrix.copy(m);
      }
    }
    this.render();
  }

  /** Draws the scene as it is. */
  render() { this.renderer.render(this.scene, this.camera); }
}
