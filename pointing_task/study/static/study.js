// The perceptual study page: draws the character from exported keypoints in a simple room, plays one
// trial at a time from /api, and posts the answers. Desktop: mouse ray. WebXR: VR button, controller ray.
// World (stimuli) frame: x forward of the character, y its left, z up, metres. three.js: y up, so
// (x, y, z)_world -> (x, z, -y)_three (a rotation, handedness kept).
import * as THREE from 'three';
import { VRButton } from 'three/addons/webxr/VRButton.js';

const STORAGE_KEY = 'pointing-study-participant';
const BALL_RADIUS = 0.07;
const DARK = 0x111111, LIGHT = 0xf2f2f2;   // balls: black while the gesture plays, white when selectable
const END_PAUSE_S = 0.3;   // the answer opens this long after the last frame

const params = new URLSearchParams(location.search);
const SPEED = params.has('test') ? Number(params.get('speed') || 1) : 1;   // tests may fast-forward playback
const $ = (id) => document.getElementById(id);
const hooks = window.__study = { frames: 0, state: 'loading', trial: null, presenting: false, lastStatus: null,
                                 errors: [] };

function w2t(p) { return new THREE.Vector3(p[0], p[2], -p[1]); }
function t2w(v) { return [v.x, -v.z, v.y]; }

// --- renderer, scene, room ------------------------------------------------------------------------
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: params.has('test') });
renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.xr.enabled = true;
document.body.prepend(renderer.domElement);
const gl = renderer.getContext();
hooks.webgl2 = renderer.capabilities.isWebGL2;
const dbg = gl.getExtension('WEBGL_debug_renderer_info');
hooks.glRenderer = dbg ? gl.getParameter(dbg.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);

const scene = new THREE.Scene();
scene.background = new THREE.Color(0xb8c4cc);
const rig = new THREE.Group();            // the participant: the XR headset moves relative to it
scene.add(rig);
const camera = new THREE.PerspectiveCamera(70, window.innerWidth / window.innerHeight, 0.05, 50);
rig.add(camera);
scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(3, 6, 2);
scene.add(sun);

const floor = new THREE.Mesh(new THREE.PlaneGeometry(12, 12), new THREE.MeshStandardMaterial({ color: 0x8a7f72 }));
floor.rotation.x = -Math.PI / 2;
scene.add(floor);
const wallMat = new THREE.MeshStandardMaterial({ color: 0xd9d4cc, side: THREE.DoubleSide });
for (const [x, z, ry] of [[-2.5, 0, Math.PI / 2], [1.5, -4, 0], [1.5, 4, 0], [5.5, 0, Math.PI / 2]]) {
  const wall = new THREE.Mesh(new THREE.PlaneGeometry(8, 3), wallMat);
  wall.position.set(x, 1.5, z);
  wall.rotation.y = ry;
  scene.add(wall);
}

// --- the character: spheres at keypoints, capsules along bones ----------------------------------------
const skin = new THREE.MeshStandardMaterial({ color: 0x6f8fb0, roughness: 0.6 });
const joint = new THREE.SphereGeometry(1, 16, 12);
const limb = new THREE.CylinderGeometry(1, 1, 1, 12);
let avatar = null;

function buildAvatar(names, bones) {
  const group = new THREE.Group();
  const joints = names.map((n) => {
    const m = new THREE.Mesh(joint, skin);
    const r = n === 'head' ? 0.1 : n.endsWith('index_tip') ? 0.018 : n === 'eyes' ? 0.0 : 0.045;
    m.scale.setScalar(r);
    m.visible = r > 0;
    group.add(m);
    return m;
  });
  const limbs = bones.map(([a, b]) => {
    const m = new THREE.Mesh(limb, skin);
    const thin = a.endsWith('wrist') || b.endsWith('toe') ? 0.02 : a === 'chest' || a === 'pelvis' ? 0.05 : 0.035;
    m.userData = { a: names.indexOf(a), b: names.indexOf(b), r: thin };
    group.add(m);
    return m;
  });
  scene.add(group);
  return { group, joints, limbs };
}

const up = new THREE.Vector3(0, 1, 0), pa = new THREE.Vector3(), pb = new THREE.Vector3(), dir = new THREE.Vector3();
function pose(frame) {  // frame: K × [x, y, z] millimetres (world frame)
  avatar.joints.forEach((m, k) => m.position.set(frame[k][0] / 1000, frame[k][2] / 1000, -frame[k][1] / 1000));
  for (const m of avatar.limbs) {
    const { a, b, r } = m.userData;
    pa.copy(avatar.joints[a].position);
    pb.copy(avatar.joints[b].position);
    dir.subVectors(pb, pa);
    const len = dir.length();
    m.position.addVectors(pa, pb).multiplyScalar(0.5);
    m.scale.set(r, Math.max(len, 1e-4), r);
    if (len > 1e-6) m.quaternion.setFromUnitVectors(up, dir.divideScalar(len));
  }
}

// --- balls (stage 2) and rating tiles (stage 1, for VR; the HTML buttons serve the desktop) --------------
const balls = [0, 1, 2].map((i) => {
  const m = new THREE.Mesh(new THREE.SphereGeometry(BALL_RADIUS, 24, 16),
                           new THREE.MeshStandardMaterial({ color: DARK, roughness: 0.4 }));
  m.userData = { choice: i };
  m.visible = false;
  scene.add(m);
  return m;
});

function digitTexture(text) {
  const c = document.createElement('canvas');
  c.width = c.height = 128;
  const g = c.getContext('2d');
  g.fillStyle = '#f2f2f2'; g.fillRect(0, 0, 128, 128);
  g.fillStyle = '#222'; g.font = 'bold 84px sans-serif'; g.textAlign = 'center'; g.textBaseline = 'middle';
  g.fillText(text, 64, 70);
  return new THREE.CanvasTexture(c);
}
const tiles = [1, 2, 3, 4, 5].map((r) => {
  const m = new THREE.Mesh(new THREE.BoxGeometry(0.14, 0.14, 0.02),
                           new THREE.MeshStandardMaterial({ map: digitTexture(String(r)) }));
  m.userData = { rating: r };
  m.visible = false;
  scene.add(m);
  return m;
});

// --- views: where the participant stands ---------------------------------------------------------------
let view = null;
let yaw = 0, pitch = 0;   // desktop camera orientation: the participant looks around by dragging
function lookToward(dirThree) {
  const d = dirThree.clone().normalize();
  yaw = Math.atan2(-d.x, -d.z);
  pitch = Math.asin(Math.max(-1, Math.min(1, d.y)));
  camera.rotation.set(pitch, yaw, 0, 'YXZ');
}
function applyView() {
  if (!view) return;
  const eye = w2t(view.eye), look = w2t(view.look_at);
  if (renderer.xr.isPresenting) {   // put the rig's floor origin under the eyes, facing the look point
    rig.position.set(eye.x, 0, eye.z);
    rig.rotation.set(0, Math.atan2(-(look.x - eye.x), -(look.z - eye.z)), 0);
    camera.position.set(0, 0, 0);
  } else {
    rig.position.set(0, 0, 0);
    rig.rotation.set(0, 0, 0);
    camera.position.copy(eye);
    // start looking where the view says (the character across, ahead side by side); the balls can be
    // far to the side, and the participant turns to them (drag, arrow keys; in VR the head)
    lookToward(new THREE.Vector3().subVectors(look, eye));
  }
  // the rating tiles: a row 0.9 m in front of the eyes, below the line of sight
  const fwd = new THREE.Vector3().subVectors(look, eye).setY(0).normalize();
  const side = new THREE.Vector3().crossVectors(fwd, up).normalize();
  tiles.forEach((m, i) => {
    m.position.copy(eye).addScaledVector(fwd, 0.9).addScaledVector(side, (i - 2) * 0.18).setY(eye.y - 0.45);
    m.lookAt(new THREE.Vector3(eye.x, m.position.y, eye.z));
  });
}
renderer.xr.addEventListener('sessionstart', () => { hooks.presenting = true; applyView(); });
renderer.xr.addEventListener('sessionend', () => { hooks.presenting = false; applyView(); });

// --- the trial loop ------------------------------------------------------------------------------------
let participant = JSON.parse(localStorage.getItem(STORAGE_KEY) || 'null');
let trial = null, playStart = 0, answerOpenedAt = 0, posting = false;

function setStatus(text) { $('status').textContent = text; }
function setState(s) { hooks.state = s; }

async function api(method, path, body) {
  const headers = { 'Content-Type': 'application/json' };
  if (participant) headers.Authorization = `Bearer ${participant.token}`;
  const res = await fetch(path, { method, headers, body: body ? JSON.stringify(body) : undefined });
  hooks.lastStatus = res.status;
  const data = await res.json().catch(() => ({}));
  return { status: res.status, data };
}

async function start() {
  const res = await api('POST', '/api/participants', { user_agent: navigator.userAgent.slice(0, 300) });
  if (res.status !== 201) return fail(res);
  participant = { id: res.data.participant_id, token: res.data.token };
  localStorage.setItem(STORAGE_KEY, JSON.stringify(participant));
  $('welcome').hidden = true;
  await nextTrial();
}

function fail(res) {
  const msg = (res.data && res.data.error) || `HTTP ${res.status}`;
  hooks.errors.push(msg);
  setStatus(`error: ${msg}`);
  setState('error');
}

async function nextTrial() {
  setState('loading');
  const res = await api('GET', `/api/participants/${participant.id}/next`);
  if (res.status === 401 || res.status === 403) {   // a stale token (e.g. a new database): start over
    localStorage.removeItem(STORAGE_KEY);
    participant = null;
    return showWelcome();
  }
  if (res.status !== 200) return fail(res);
  const { done, progress } = res.data;
  if (done) {
    trial = null;
    balls.forEach((b) => { b.visible = false; });
    tiles.forEach((t) => { t.visible = false; });
    $('question').textContent = '';
    $('rating').hidden = true;
    $('done').hidden = false;
    setStatus(`finished: ${progress.answered} of ${progress.total}`);
    return setState('done');
  }
  trial = res.data.trial;
  hooks.trial = { id: trial.id, stage: trial.stage, condition: trial.view.condition };
  view = trial.view;
  applyView();
  const stage = trial.stage === 1 ? 'Part 1 of 2: naturalness' : 'Part 2 of 2: which ball?';
  setStatus(`${stage} · trial ${progress.answered + 1} of ${progress.total}`);
  $('question').textContent = trial.question;
  $('hint').textContent = trial.stage === 1 ? 'Watch the gesture.' : 'Watch the gesture; choose when the balls turn white. Drag to look around.';
  $('rating').hidden = true;
  tiles.forEach((t) => { t.visible = false; });
  balls.forEach((b, i) => {
    b.visible = trial.stage === 2;
    b.material.color.setHex(DARK);
    if (trial.balls) b.position.copy(w2t(trial.balls[i]));
  });
  pose(trial.motion.keypoints_mm[0]);
  playStart = performance.now();
  setState('playing');
}

function openAnswer() {
  answerOpenedAt = performance.now();
  if (trial.stage === 1) {
    $('rating').hidden = false;
    tiles.forEach((t) => { t.visible = true; });
    $('hint').textContent = renderer.xr.isPresenting ? 'Point at a number and pull the trigger.' : 'Click a number.';
  } else {
    balls.forEach((b) => b.material.color.setHex(LIGHT));
    $('hint').textContent = renderer.xr.isPresenting ? 'Aim at a ball and pull the trigger.'
      : 'Click the ball (drag to look around).';
  }
  setState('answer');
}

async function answer(body) {
  if (posting || hooks.state !== 'answer') return;
  posting = true;
  setState('posting');
  const res = await api('POST', `/api/participants/${participant.id}/answers`,
                        { trial_id: trial.id, ...body, response_ms: performance.now() - answerOpenedAt });
  posting = false;
  if (res.status !== 201 && res.status !== 409) return fail(res);   // 409: answered already (a double click)
  await nextTrial();
}

// --- selection: mouse ray (desktop) and controller rays (WebXR) ------------------------------------------
const raycaster = new THREE.Raycaster();
function pick(ray) {
  raycaster.ray.copy(ray);
  const targets = trial && hooks.state === 'answer' ? (trial.stage === 1 ? tiles : balls) : [];
  const hit = raycaster.intersectObjects(targets, false)[0];
  return hit ? hit.object : null;
}
function choose(obj) {
  if (!obj) return;
  if (obj.userData.rating) answer({ rating: obj.userData.rating });
  else answer({ choice: obj.userData.choice });
}
let dragFrom = null, dragged = 0;
renderer.domElement.addEventListener('pointerdown', (ev) => { dragFrom = [ev.clientX, ev.clientY]; dragged = 0; });
window.addEventListener('pointerup', () => { dragFrom = null; });
renderer.domElement.addEventListener('pointermove', (ev) => {
  if (!dragFrom || renderer.xr.isPresenting) return;
  const dx = ev.clientX - dragFrom[0], dy = ev.clientY - dragFrom[1];
  dragged += Math.abs(dx) + Math.abs(dy);
  dragFrom = [ev.clientX, ev.clientY];
  yaw += dx * 0.005;
  pitch = Math.max(-1.4, Math.min(1.4, pitch + dy * 0.005));
  camera.rotation.set(pitch, yaw, 0, 'YXZ');
});
window.addEventListener('keydown', (ev) => {   // arrow keys look around too
  const step = { ArrowLeft: [0.08, 0], ArrowRight: [-0.08, 0], ArrowUp: [0, 0.08], ArrowDown: [0, -0.08] }[ev.key];
  if (!step || renderer.xr.isPresenting) return;
  yaw += step[0];
  pitch = Math.max(-1.4, Math.min(1.4, pitch + step[1]));
  camera.rotation.set(pitch, yaw, 0, 'YXZ');
});
renderer.domElement.addEventListener('click', (ev) => {
  if (dragged > 6) return;   // the end of a drag, not a click
  const ndc = new THREE.Vector2((ev.clientX / window.innerWidth) * 2 - 1, -(ev.clientY / window.innerHeight) * 2 + 1);
  camera.updateMatrixWorld();   // the view may have turned since the last frame
  raycaster.setFromCamera(ndc, camera);
  choose(pick(raycaster.ray));
});
$('rating').addEventListener('click', (ev) => {
  const r = ev.target.dataset && ev.target.dataset.rating;
  if (r) answer({ rating: Number(r) });
});

const controllerRay = (c) => {
  const m = new THREE.Matrix4().extractRotation(c.matrixWorld);
  return new THREE.Ray(new THREE.Vector3().setFromMatrixPosition(c.matrixWorld),
                       new THREE.Vector3(0, 0, -1).applyMatrix4(m).normalize());
};
const controllers = [0, 1].map((i) => {
  const c = renderer.xr.getController(i);
  const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3(0, 0, -1)]),
                              new THREE.LineBasicMaterial({ color: 0xff3030 }));
  line.scale.z = 5;
  c.add(line);
  c.addEventListener('select', () => { hooks.xrSelects = (hooks.xrSelects || 0) + 1; choose(pick(controllerRay(c))); });
  rig.add(c);
  return c;
});

// --- test hooks: screen positions of the selectable things (desktop camera) --------------------------
function toScreen(obj) {
  camera.updateMatrixWorld();
  const p = obj.getWorldPosition(new THREE.Vector3()).project(camera);
  return { x: (p.x + 1) / 2 * window.innerWidth, y: (1 - p.y) / 2 * window.innerHeight };
}
hooks.ballScreen = (i) => toScreen(balls[i]);
hooks.tileScreen = (r) => toScreen(tiles[r - 1]);
hooks.lookAt = (worldPoint) => { lookToward(w2t(worldPoint).sub(camera.position)); return true; };
hooks.nearestBall = () => {   // the ball no other ball can hide (tests click it)
  const d = balls.map((b) => b.position.distanceTo(camera.getWorldPosition(new THREE.Vector3())));
  return d.indexOf(Math.min(...d));
};
hooks.ballColor = (i) => balls[i].material.color.getHex();
hooks.ballWorld = (i) => t2w(balls[i].getWorldPosition(new THREE.Vector3()));
hooks.tileWorld = (r) => t2w(tiles[r - 1].getWorldPosition(new THREE.Vector3()));
hooks.aimController = (i, worldPoint) => {   // WebXR emulation: aim the emulated controller at a point
  const dev = hooks.xrDevice;
  if (!dev) return false;
  const ctrl = dev.controllers[i === 0 ? 'left' : 'right'];
  const from = w2t(view.eye).add(new THREE.Vector3(0, -0.3, 0)).applyMatrix4(new THREE.Matrix4().copy(rig.matrixWorld).invert());
  const to = w2t(worldPoint).applyMatrix4(new THREE.Matrix4().copy(rig.matrixWorld).invert());
  const q = new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 0, -1), to.clone().sub(from).normalize());
  ctrl.position.set(from.x, from.y, from.z);
  ctrl.quaternion.set(q.x, q.y, q.z, q.w);
  return true;
};

// --- frame loop ------------------------------------------------------------------------------------------
function onFrame() {
  hooks.frames++;
  if (trial && hooks.state === 'playing') {
    const m = trial.motion;
    const t = SPEED * (performance.now() - playStart) / 1000;
    pose(m.keypoints_mm[Math.min(m.frames - 1, Math.floor(t * m.fps))]);
    if (t > (m.frames - 1) / m.fps + END_PAUSE_S) openAnswer();
  }
  renderer.render(scene, camera);
}

function showWelcome() {
  $('welcome').hidden = false;
  setStatus('');
  setState('welcome');
}

window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
});

async function main() {
  const design = await (await fetch('/api/design')).json();
  avatar = buildAvatar(design.keypoint_names, design.bones);
  if (params.get('emulate')) {   // WebXR emulation (iwer) for headless tests and development without a headset
    const { XRDevice, metaQuest3 } = await import('/static/vendor/iwer/iwer.module.min.js');
    const dev = new XRDevice(metaQuest3);
    dev.installRuntime({ forceInstall: true });
    hooks.xrDevice = dev;
  }
  document.body.appendChild(VRButton.createButton(renderer));
  renderer.setAnimationLoop(onFrame);
  $('start').addEventListener('click', start);
  if (participant) await nextTrial();   // a reload resumes where the participant was
  else showWelcome();
}
main().catch((e) => { hooks.errors.push(String(e)); setStatus(`error: ${e}`); setState('error'); });
