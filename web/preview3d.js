/* The 3D geometry preview: the scene of POST /api/v1/cases/scene drawn with three.js (vendored),
   rotatable with the mouse (OrbitControls). Solids grey, fluid translucent blue, the domain as a
   wireframe box, probes as small spheres and water-height gauges as vertical lines; z is up.
   app.js drives it through window.sphPreview3d = { show(scene) -> bool, clear() }. */
import * as THREE from "./vendor/three.module.min.js";
import { OrbitControls } from "./vendor/OrbitControls.js";

const COLORS = { fluid: 0x2f81f7, solid: 0x8c959f, edge: 0x5f6b78, domain: 0x5f6b78, probe: 0xd1242f, gauge: 0x8250df };
const box = document.getElementById("preview3d");
let view = null;          // { renderer, scene, camera, controls, content } once WebGL is up
let fittedTo = "";        // the domain the camera was last fitted to

function start() {
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    box.dataset.state = "no-webgl";
    return null;
  }
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xfcfdfe);
  box.append(renderer.domElement);
  const scene = new THREE.Scene();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8899aa, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(-1, -2, 3);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(40, 1, 1e-3, 1e4);
  camera.up.set(0, 0, 1);
  const controls = new OrbitControls(camera, renderer.domElement);
  const content = new THREE.Group();
  scene.add(content);
  const v = { renderer, scene, camera, controls, content };
  const render = () => renderer.render(scene, camera);
  controls.addEventListener("change", render);
  new ResizeObserver(() => { resize(v); render(); }).observe(box);
  v.render = render;
  return v;
}

function resize(v) {
  const w = box.clientWidth || 1, h = box.clientHeight || 1;
  v.renderer.setSize(w, h, false);
  v.camera.aspect = w / h;
  v.camera.updateProjectionMatrix();
}

function dispose(group) {
  group.traverse(o => { o.geometry?.dispose(); o.material?.dispose(); });
  group.clear();
}

function soup(shape) {
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.Float32BufferAttribute(shape.vertices.flat(), 3));
  g.setIndex(shape.faces.flat());
  g.computeVertexNormals();
  return g;
}

/* Obstacles are opaque; a tank's walls and the fluid are see-through, so what is inside shows. */
function addShape(group, shape) {
  const g = soup(shape);
  const fluid = shape.kind === "fluid", seeThrough = fluid || shape.type === "tank";
  const mat = new THREE.MeshStandardMaterial({
    color: fluid ? COLORS.fluid : COLORS.solid, roughness: 0.8, metalness: 0, side: THREE.DoubleSide,
    flatShading: true, transparent: seeThrough, opacity: fluid ? 0.45 : seeThrough ? 0.25 : 1,
    depthWrite: !seeThrough,
  });
  const mesh = new THREE.Mesh(g, mat);
  mesh.renderOrder = fluid ? 3 : seeThrough ? 2 : 1;     // translucent after the opaque
  mesh.name = shape.name;
  group.add(mesh);
  const edges = new THREE.LineSegments(new THREE.EdgesGeometry(g, 30),
    new THREE.LineBasicMaterial({ color: fluid ? COLORS.fluid : COLORS.edge }));
  group.add(edges);
  return shape.faces.length;
}

function show(sc) {
  if (!view) view = start();
  if (!view) return false;
  dispose(view.content);
  const lo = new THREE.Vector3(...sc.domain.min), hi = new THREE.Vector3(...sc.domain.max);
  const size = hi.clone().sub(lo), centre = lo.clone().add(hi).multiplyScalar(0.5);
  const diag = size.length() || 1;
  let triangles = 0;
  for (const s of sc.shapes) if (s.vertices && s.faces.length) triangles += addShape(view.content, s);
  const domain = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.BoxGeometry(size.x, size.y, size.z)),
    new THREE.LineDashedMaterial({ color: COLORS.domain, dashSize: diag / 80, gapSize: diag / 120 }));
  domain.position.copy(centre);
  domain.computeLineDistances();
  view.content.add(domain);
  const r = diag / 100;
  for (const p of sc.probes) {
    if (p.line) {
      const g = new THREE.BufferGeometry().setFromPoints(p.line.map(q => new THREE.Vector3(...q)));
      view.content.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color: COLORS.gauge })));
    } else if (p.position) {
      // Probes sit on or in walls: drawn over everything so that none is hidden.
      const ball = new THREE.Mesh(new THREE.SphereGeometry(r, 16, 12),
        new THREE.MeshBasicMaterial({ color: COLORS.probe, depthTest: false, transparent: true }));
      ball.renderOrder = 4;
      ball.position.set(...p.position);
      ball.name = p.name;
      view.content.add(ball);
    }
  }
  const key = JSON.stringify(sc.domain);
  if (key !== fittedTo) {        // a new domain: look at it from the front, a little above
    fittedTo = key;
    const dir = new THREE.Vector3(-0.55, -1.3, 0.75).normalize();
    view.camera.position.copy(centre).addScaledVector(dir, 1.25 * diag);
    view.camera.near = diag / 1000; view.camera.far = diag * 100;
    view.controls.target.copy(centre);
    view.controls.update();
  }
  resize(view);
  view.render();
  Object.assign(box.dataset, { state: "ready", shapes: String(sc.shapes.length), triangles: String(triangles),
    probes: String(sc.probes.length) });
  return true;
}

function clear() {
  if (view) { dispose(view.content); view.render(); }
  box.dataset.state = "empty";
}

window.sphPreview3d = { show, clear };
window.dispatchEvent(new Event("sph-preview3d"));
