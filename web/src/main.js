// OpenMaster live page: a Foxglove WebSocket client of the live server. Decodes the CDR channels
// with readers built from the advertised ros2msg schemas, draws both console arms (from the
// served URDF) and both FR3 followers (modified DH), shows per-hand panels, and publishes
// session controls and hands-on input as JSON on client channels. In a practice-scene session
// (the simulated follower's instrument, objects and tissue channels) it also draws that scene
// (src/practice.js), stands the FR3s at their real bases in it, and shows an endoscope view.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { loadUrdf } from "./urdf.js";
import { Fr3 } from "./fr3.js";
import { PracticeScene, EndoscopeView } from "./practice.js";

const SIDES = ["right", "left"];
const STATE = ["disabled", "released", "engaged", "fault"];
const REASON = [
  "none (following)", "disabled", "released", "stale", "invalid flags", "decode error",
  "sequence gap", "jump", "workspace", "insertion depth", "follower fault", "e-stop",
  "needs re-engage",
];
const PROTECTION = ["normal", "derating", "cut-off"];
// Placement of the four arms in the scene (display only), m.
const CONSOLE_BASE = { right: [0, -0.3, 0], left: [0, 0.3, 0] };
const FOLLOWER_BASE = { right: [1.4, -0.45, 0], left: [1.4, 0.45, 0] };
// Practice scene: its frame S (the follower scene, table top at z 0.75 m) → page is this
// translation, m, which puts the task area about where FOLLOWER_BASE puts the followers and the
// table top on the page's grid (z 0). Once practice data arrive the FR3 roots (frame F) stand at
// their real bases in S (InstrumentState base_position/base_yaw) under the same transform.
const PRACTICE_S_TO_PAGE = [1.4, 0, -0.75];
const PRACTICE_TOPICS = {
  "/openmaster/scene/objects": "objects",
  "/openmaster/scene/tissue": "tissue",
};

const body = document.body;
const hands = Object.fromEntries(
  SIDES.map((s) => [s, { leaderQ: null, followerQ: null, state: null, grasp: null, wrist: null }]),
);
let messageCount = 0;
let streamTimeNs = 0n; // the newest message's log time (ns), the session's clock as streamed

// ---------------------------------------------------------------------------------------------
// Scene
const container = document.getElementById("scene");
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
// First in #scene (before the endoscope inset's canvas): tests read the free view as "#scene canvas".
container.prepend(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x20252c);
scene.up = new THREE.Vector3(0, 0, 1);
const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 50);
camera.up.set(0, 0, 1);
camera.position.set(-1.3, -1.9, 1.4);
const orbit = new OrbitControls(camera, renderer.domElement);
orbit.target.set(0.7, 0, 0.35);
orbit.update();
scene.add(new THREE.HemisphereLight(0xffffff, 0x445566, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(1, -2, 3);
scene.add(sun);
const grid = new THREE.GridHelper(4, 40, 0x556070, 0x333a44);
grid.rotation.x = Math.PI / 2;
scene.add(grid);

function resize() {
  const w = container.clientWidth || 800;
  const h = container.clientHeight || 600;
  renderer.setSize(w, h);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
window.addEventListener("resize", resize);
resize();

const consoleArms = {};
const followers = {};
const handles = {};
for (const side of SIDES) {
  const f = new Fr3(side === "right" ? 0xd0d4da : 0xc8c0b0);
  f.root.position.set(...FOLLOWER_BASE[side]);
  scene.add(f.root);
  followers[side] = f;
}

// The practice scene joins the page's scene at its first message (a bench session draws exactly
// what it drew before); the endoscope inset opens with it.
const practice = new PracticeScene({ sToPage: PRACTICE_S_TO_PAGE });
const endoscopeBox = document.getElementById("endoscope");
const endoscope = new EndoscopeView(endoscopeBox, scene, practice.endoscopeCamera);
endoscopeBox.addEventListener("click", () => endoscopeBox.classList.toggle("large"));
let practiceSeen = false;
function notePractice() {
  if (practiceSeen) return;
  practiceSeen = true;
  scene.add(practice.group);
  document.getElementById("practice").hidden = false;
  body.dataset.practice = "1";
}

loadUrdf("models/console_arm.urdf")
  .then((model) => {
    for (const side of SIDES) {
      const arm = model.instantiate(side === "right" ? 0x4f8fd8 : 0xd88f4f);
      arm.root.position.set(...CONSOLE_BASE[side]);
      scene.add(arm.root);
      consoleArms[side] = arm;
      const handle = new THREE.Mesh(
        new THREE.SphereGeometry(0.025, 20, 14),
        new THREE.MeshStandardMaterial({ color: 0x66dd88, transparent: true, opacity: 0.85 }),
      );
      handle.userData.side = side;
      arm.tool.add(handle);
      handles[side] = handle;
    }
    body.dataset.urdfJoints = String(model.jointNames.length);
  })
  .catch((e) => log(`URDF: ${e.message}`));

function countMeshes() {
  let n = 0;
  scene.traverse((o) => {
    if (o.isMesh && o.visible) n += 1;
  });
  return n;
}

// ---------------------------------------------------------------------------------------------
// Panels
function panel(side) {
  const el = document.getElementById(`hand-${side}`);
  el.innerHTML = `<h3>${side} hand</h3><table>
    <tr><td>engagement</td><td class="state">–</td></tr>
    <tr><td>reason</td><td class="reason">–</td></tr>
    <tr><td>tracking error</td><td class="track">–</td></tr>
    <tr><td>RCM deviation</td><td class="rcm">–</td></tr>
    <tr><td>grasp</td><td class="grasp">–</td></tr>
    <tr><td>wrist current q7 / q8</td><td class="cur">–</td></tr>
    <tr><td>wrist temp q7 / q8</td><td class="temp">–</td></tr>
    <tr><td>wrist protection</td><td class="prot">–</td></tr>
  </table>`;
  return (cls) => el.querySelector(`.${cls}`);
}
const cells = Object.fromEntries(SIDES.map((s) => [s, panel(s)]));

function updatePanels() {
  for (const side of SIDES) {
    const h = hands[side];
    const c = cells[side];
    if (h.state) {
      const st = STATE[h.state.state] ?? `? ${h.state.state}`;
      c("state").textContent = st;
      c("state").className = `state ${st}`;
      c("reason").textContent = REASON[h.state.reason] ?? `? ${h.state.reason}`;
      const e = Math.hypot(...h.state.target.map((t, i) => t - h.state.tip[i]));
      c("track").textContent = `${(e * 1000).toFixed(2)} mm`;
      c("rcm").textContent = `${(h.state.rcm_deviation * 1000).toFixed(2)} mm`;
      body.dataset[`state${cap(side)}`] = st;
      body.dataset[`trackingErrorMm${cap(side)}`] = (e * 1000).toFixed(3);
    }
    if (h.grasp) c("grasp").textContent = `${h.grasp.grasp.toFixed(3)}${h.grasp.ok ? "" : " (stale)"}`;
    if (h.wrist) {
      const w = h.wrist;
      c("cur").textContent = `${w.current_reported[0].toFixed(2)} / ${w.current_reported[1].toFixed(2)} A`;
      c("temp").textContent = `${w.temperature_model[0].toFixed(1)} / ${w.temperature_model[1].toFixed(1)} °C`;
      c("prot").textContent = PROTECTION[w.protection] ?? `? ${w.protection}`;
    }
  }
}
const cap = (s) => s[0].toUpperCase() + s.slice(1);

function log(text) {
  const el = document.getElementById("log");
  el.textContent = `${text}\n${el.textContent}`.slice(0, 2000);
}

// ---------------------------------------------------------------------------------------------
// Practice readouts (panel and data attributes, ≤ 10 Hz). Positions in S, mm.
const mm = (a) => Array.from(a, (v) => (v * 1000).toFixed(2)).join(",");
const pcell = (cls) => document.querySelector(`#practice .${cls}`);
const _flange = new THREE.Vector3();
const _tip = new THREE.Vector3();
function updatePractice() {
  const st = practice.stats;
  const d = body.dataset;
  d.practiceInstruments = String(st.instruments);
  d.practicePieces = String(st.pieces);
  d.practiceElements = String(st.elements);
  d.piecesInTarget = String(st.piecesInTarget);
  d.tissueForceMax = st.tissueForceMax.toFixed(3);
  d.forceThreshold = st.forceThreshold.toFixed(3);
  d.sacDisplacementMm = (st.maxDisplacement * 1000).toFixed(3);
  const objects = practice.latest.objects;
  if (objects && objects.piece_position.length >= 3) d.piece0 = mm(objects.piece_position.slice(0, 3));
  d.endoscopeLook = mm(practice.endoscopeLook);
  for (const side of SIDES) {
    const m = practice.latest[side];
    if (!m) continue;
    const C = cap(side);
    d[`grip${C}`] = mm(m.grip_position);
    d[`held${C}`] = String(m.held_piece);
    d[`jaw${C}`] = `${m.jaw_a.toFixed(4)},${m.jaw_b.toFixed(4)}`;
    d[`pinch${C}`] = m.pinch_force.toFixed(3);
    d[`tissueForce${C}`] = m.tissue_force.toFixed(3);
    d[`touch${C}`] = m.touches_other_instrument ? "1" : "0";
    d[`wristLinkMm${C}`] = (practice.instruments[side].wristLinkM * 1000).toFixed(2);
    // Does the drawn FR3 meet the instrument? Its flange (DH, at the base the message gives) off
    // the shaft line (shaft_end along shaft_axis), and its measured tip (follower_state, F) off
    // the shaft end, mm.
    const f = followers[side];
    const [ex, ey, ez] = m.shaft_end;
    if (m.shaft_axis && m.base_position) {
      practice.pageToS(f.flange.getWorldPosition(_flange), _flange);
      const [ax, ay, az] = m.shaft_axis;
      const rx = _flange.x - ex, ry = _flange.y - ey, rz = _flange.z - ez;
      const off = Math.hypot(ry * az - rz * ay, rz * ax - rx * az, rx * ay - ry * ax);
      d[`flangeLineMm${C}`] = (off * 1000).toFixed(2);
    }
    if (hands[side].state && m.base_position) {
      f.root.localToWorld(_tip.fromArray(hands[side].state.tip));
      practice.pageToS(_tip, _tip);
      d[`tipShaftEndMm${C}`] = (Math.hypot(_tip.x - ex, _tip.y - ey, _tip.z - ez) * 1000).toFixed(2);
    }
    pcell(`held-${side}`).textContent = m.held_piece >= 0 ? `piece ${m.held_piece}` : "–";
    pcell(`pinch-${side}`).textContent = `${m.pinch_force.toFixed(2)} N`;
    pcell(`tissue-${side}`).textContent = `${m.tissue_force.toFixed(2)} N`;
    pcell(`jaw-${side}`).textContent = `${m.jaw_a.toFixed(2)}/${m.jaw_b.toFixed(2)}`;
  }
  pcell("target").textContent = `${st.piecesInTarget} of ${st.pieces}`;
  pcell("force").textContent = `${st.tissueForceMax.toFixed(2)} / ${st.forceThreshold.toFixed(2)} N`;
  pcell("force").className = `force${st.tissueForceMax >= st.forceThreshold && st.forceThreshold > 0 ? " fault" : ""}`;
  pcell("disp").textContent = `${(st.maxDisplacement * 1000).toFixed(2)} / ${(st.retractionTarget * 1000).toFixed(2)} mm`;
}

// ---------------------------------------------------------------------------------------------
// Foxglove WebSocket client
const channels = new Map(); // id → {topic, reader}
let ws = null;
let clientChannels = { control: null, handsOn: null };

// The session token the server printed with the page URL (…/?token=<hex>): sent as the query
// parameter of the WebSocket URL; without it the server offers no clientPublish (view only).
const sessionToken = new URLSearchParams(location.search).get("token");

function connect() {
  const query = sessionToken ? `?token=${encodeURIComponent(sessionToken)}` : "";
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/${query}`;
  ws = new WebSocket(url, ["foxglove.sdk.v1", "foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => {
    document.getElementById("conn").textContent = `connected (${ws.protocol})`;
    document.getElementById("conn").dataset.connected = "1";
  };
  ws.onclose = () => {
    document.getElementById("conn").textContent = "disconnected — retrying";
    document.getElementById("conn").dataset.connected = "0";
    channels.clear();
    clientChannels = { control: null, handsOn: null };
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => (typeof ev.data === "string" ? onJson(JSON.parse(ev.data)) : onBinary(ev.data));
}

function onJson(msg) {
  if (msg.op === "serverInfo") {
    const canCommand = !!msg.capabilities?.includes("clientPublish");
    body.dataset.commands = canCommand ? "1" : "0";
    for (const b of document.querySelectorAll("#controls button[data-cmd]")) b.disabled = !canCommand;
    if (!canCommand) {
      log(sessionToken
        ? "view only: the server did not accept this page's token (view-only session, or not the URL it printed)"
        : "view only: to command, open the URL with ?token=… that the session printed");
    }
    if (canCommand) {
      clientChannels = { control: 1, handsOn: 2 };
      ws.send(JSON.stringify({
        op: "advertise",
        channels: [
          { id: 1, topic: "/openmaster/control", encoding: "json", schemaName: "openmaster/Control" },
          { id: 2, topic: "/openmaster/hands_on", encoding: "json", schemaName: "openmaster/HandsOn" },
        ],
      }));
    }
  } else if (msg.op === "advertise") {
    const subs = [];
    for (const ch of msg.channels) {
      if (ch.encoding !== "cdr" || ch.schemaEncoding !== "ros2msg") continue;
      try {
        channels.set(ch.id, { topic: ch.topic, reader: new MessageReader(parse(ch.schema, { ros2: true })) });
        subs.push({ id: ch.id, channelId: ch.id });
      } catch (e) {
        log(`schema ${ch.schemaName}: ${e.message}`);
      }
    }
    if (subs.length) ws.send(JSON.stringify({ op: "subscribe", subscriptions: subs }));
    body.dataset.channels = String(channels.size);
  } else if (msg.op === "status") {
    log(`server: ${msg.message}`);
  }
}

function onBinary(buf) {
  const view = new DataView(buf);
  if (view.getUint8(0) !== 0x01) return;
  const ch = channels.get(view.getUint32(1, true));
  if (!ch) return;
  const m = /^\/openmaster\/(right|left)\/(.+)$/.exec(ch.topic);
  const sceneTopic = PRACTICE_TOPICS[ch.topic];
  if (!m && !sceneTopic) return;
  let msg;
  try {
    msg = ch.reader.readMessage(new Uint8Array(buf, 13));
  } catch (e) {
    log(`${ch.topic}: ${e.message}`);
    return;
  }
  messageCount += 1;
  const stamp = view.getBigUint64(5, true);
  if (stamp > streamTimeNs) streamTimeNs = stamp;
  if (sceneTopic) {
    notePractice();
    if (sceneTopic === "objects") practice.setObjects(msg);
    else practice.setTissue(msg);
    return;
  }
  const h = hands[m[1]];
  switch (m[2]) {
    case "leader/measured_js": h.leaderQ = { name: msg.name, position: Array.from(msg.position) }; break;
    case "follower/measured_js": h.followerQ = Array.from(msg.position); break;
    case "follower_state": h.state = { ...msg, tip: Array.from(msg.tip), target: Array.from(msg.target) }; break;
    case "grasp": h.grasp = msg; break;
    case "wrist/state": h.wrist = { ...msg, current_reported: Array.from(msg.current_reported), temperature_model: Array.from(msg.temperature_model) }; break;
    case "follower/instrument": notePractice(); practice.setInstrument(m[1], msg); break;
    default: break;
  }
}

function publish(channelId, obj) {
  if (!ws || ws.readyState !== WebSocket.OPEN || channelId == null) return false;
  const payload = new TextEncoder().encode(JSON.stringify(obj));
  const frame = new Uint8Array(5 + payload.length);
  frame[0] = 0x01;
  new DataView(frame.buffer).setUint32(1, channelId, true);
  frame.set(payload, 5);
  ws.send(frame);
  return true;
}

// Engage/Release latch the hand's pedal; hands-on messages carry it (latched or Space held).
const pedalLatched = { right: false, left: false };
for (const b of document.querySelectorAll("#controls button[data-cmd]")) {
  b.addEventListener("click", () => {
    const cmd = { cmd: b.dataset.cmd, side: b.dataset.side };
    for (const side of SIDES) {
      if (cmd.side !== side && cmd.side !== "both") continue;
      if (cmd.cmd === "engage") pedalLatched[side] = true;
      if (cmd.cmd === "release" || cmd.cmd === "disable") pedalLatched[side] = false;
    }
    if (cmd.cmd === "scale") cmd.value = Number(document.getElementById("scale").value);
    const ok = publish(clientChannels.control, cmd);
    log(`${ok ? "sent" : "not connected:"} ${JSON.stringify(cmd)}`);
    body.dataset.lastControl = JSON.stringify(cmd);
  });
}

// ---------------------------------------------------------------------------------------------
// Hands-on input: mouse drag of the handle, keys, gamepad → {"cmd":"hand", ...} at ≤ 50 Hz.
const input = { dx: 0, dy: 0, dz: 0, twist: 0, yaw: 0, grasp: 0, clutch: false };
// Displacement sent so far per hand (W = scene frame), m: what the simulated hand was asked to do.
const sent = { right: [0, 0, 0], left: [0, 0, 0] };
const keys = new Set();
let drag = null;
const raycaster = new THREE.Raycaster();
const handsOnBox = document.getElementById("handson");
const handsOnSide = () => document.querySelector("input[name=hside]:checked").value;

function pointer(ev) {
  const r = renderer.domElement.getBoundingClientRect();
  return new THREE.Vector2(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1);
}
renderer.domElement.addEventListener("pointerdown", (ev) => {
  if (!handsOnBox.checked || !handles[handsOnSide()]) return;
  raycaster.setFromCamera(pointer(ev), camera);
  if (raycaster.intersectObject(handles[handsOnSide()]).length === 0) return;
  orbit.enabled = false;
  drag = { x: ev.clientX, y: ev.clientY };
  renderer.domElement.setPointerCapture(ev.pointerId);
});
renderer.domElement.addEventListener("pointermove", (ev) => {
  if (!drag) return;
  // Screen motion → world displacement in the camera's view plane (depth with shift), m.
  const metresPerPixel = camera.position.distanceTo(orbit.target) * 0.0009;
  const px = ev.clientX - drag.x;
  const py = ev.clientY - drag.y;
  drag = { x: ev.clientX, y: ev.clientY };
  const right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0);
  const up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
  const fwd = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 2).negate();
  const d = ev.shiftKey
    ? fwd.multiplyScalar(-py * metresPerPixel)
    : right.multiplyScalar(px * metresPerPixel).add(up.multiplyScalar(-py * metresPerPixel));
  input.dx += d.x;
  input.dy += d.y;
  input.dz += d.z;
});
const endDrag = () => {
  drag = null;
  orbit.enabled = true;
};
renderer.domElement.addEventListener("pointerup", endDrag);
renderer.domElement.addEventListener("pointercancel", endDrag);
window.addEventListener("keydown", (ev) => {
  if (!handsOnBox.checked || ev.target.tagName === "INPUT" && ev.target.type === "number") return;
  keys.add(ev.code);
  if (ev.code === "Space") ev.preventDefault();
});
window.addEventListener("keyup", (ev) => keys.delete(ev.code));

let lastSend = 0;
function pollHandsOn(now, dt) {
  if (!handsOnBox.checked) return;
  input.twist = (keys.has("KeyE") ? 1 : 0) - (keys.has("KeyQ") ? 1 : 0); // rad/s command, ±1
  input.yaw = (keys.has("KeyX") ? 1 : 0) - (keys.has("KeyZ") ? 1 : 0); // the wrist's other axis (q8)
  if (keys.has("KeyG")) input.grasp = Math.min(1, input.grasp + dt);
  if (keys.has("KeyF")) input.grasp = Math.max(0, input.grasp - dt);
  input.clutch = keys.has("Space") || pedalLatched[handsOnSide()];
  for (const pad of navigator.getGamepads ? navigator.getGamepads() : []) {
    if (!pad) continue;
    const dead = (v) => (Math.abs(v) < 0.12 ? 0 : v);
    const speed = 0.08; // m/s at full stick
    input.dx += dead(pad.axes[1] ?? 0) * -speed * dt;
    input.dy += dead(pad.axes[0] ?? 0) * -speed * dt;
    input.dz += dead(pad.axes[3] ?? 0) * -speed * dt;
    input.twist += (pad.buttons[5]?.pressed ? 1 : 0) - (pad.buttons[4]?.pressed ? 1 : 0);
    const trig = pad.buttons[7]?.value ?? 0;
    if (trig > 0.05 || (pad.buttons[6]?.value ?? 0) > 0.05) input.grasp = trig;
    input.clutch ||= !!pad.buttons[0]?.pressed;
    break;
  }
  if (now - lastSend < 20) return;
  const moved = input.dx || input.dy || input.dz || input.twist || input.yaw;
  if (!moved && !input.clutch && now - lastSend < 200) return;
  lastSend = now;
  const msg = { cmd: "hand", side: handsOnSide(), dx: input.dx, dy: input.dy, dz: input.dz,
    twist: input.twist, yaw: input.yaw, grasp: input.grasp, clutch: input.clutch };
  if (publish(clientChannels.handsOn, msg)) {
    const acc = sent[msg.side];
    acc[0] += msg.dx;
    acc[1] += msg.dy;
    acc[2] += msg.dz;
    body.dataset[`handsOnSent${cap(msg.side)}`] = acc.map((v) => v.toFixed(6)).join(",");
  }
  document.getElementById("handson-state").textContent =
    `grasp ${input.grasp.toFixed(2)}  clutch ${input.clutch ? "pressed" : "up"}  twist ${input.twist}  yaw ${input.yaw}`;
  body.dataset.lastHand = JSON.stringify(msg);
  input.dx = input.dy = input.dz = 0;
}

// ---------------------------------------------------------------------------------------------
// Frame loop
let frames = 0;
let lastT = performance.now();
let rateT = lastT;
let rateCount = 0;
let panelsT = -Infinity;
function frame(now) {
  const dt = Math.min(0.1, (now - lastT) / 1000);
  lastT = now;
  if (practiceSeen) {
    practice.update();
    for (const side of SIDES) {
      // The FR3 at its real base in S; the instrument's jaws mark the tip instead of the spheres.
      if (practice.placeBase(side, followers[side].root)) followers[side].markers = false;
    }
  }
  for (const side of SIDES) {
    const h = hands[side];
    if (h.leaderQ && consoleArms[side]) consoleArms[side].setJoints(h.leaderQ.name, h.leaderQ.position);
    if (h.followerQ) followers[side].setJoints(h.followerQ);
    if (h.state) followers[side].setTip(h.state.tip, h.state.target);
    if (h.leaderQ) body.dataset[`leaderQ${cap(side)}`] = h.leaderQ.position.map((q) => q.toFixed(4)).join(",");
    if (h.followerQ) body.dataset[`followerQ${cap(side)}`] = h.followerQ.map((q) => q.toFixed(4)).join(",");
  }
  pollHandsOn(now, dt);
  // Where each handle is on screen (client px), for scripted drags and tests.
  const rect = renderer.domElement.getBoundingClientRect();
  for (const side of SIDES) {
    if (!handles[side]) continue;
    const p = handles[side].getWorldPosition(new THREE.Vector3()).project(camera);
    body.dataset[`handleScreen${cap(side)}`] =
      `${(rect.left + ((p.x + 1) / 2) * rect.width).toFixed(1)},${(rect.top + ((1 - p.y) / 2) * rect.height).toFixed(1)}`;
  }
  // The panels at ≤ 10 Hz of wall time, not every N frames: a page that draws at 1 fps (software
  // WebGL on a loaded machine) still shows the engagement state within a frame.
  if (now - panelsT >= 100) {
    updatePanels();
    if (practiceSeen) updatePractice();
    panelsT = now;
  }
  renderer.render(scene, camera);
  if (practiceSeen) {
    endoscope.show();
    if (endoscope.render()) {
      body.dataset.endoscope = "1";
      body.dataset.endoscopeFrames = String(endoscope.frames);
      const r = endoscope.renderer.domElement.getBoundingClientRect();
      body.dataset.endoscopeRect = [r.left, r.top, r.width, r.height].map((v) => v.toFixed(1)).join(",");
    }
  }
  frames += 1;
  rateCount += 1;
  if (now - rateT > 1000) {
    document.getElementById("rate").textContent = `${messageCount} messages, ${rateCount} fps`;
    rateT = now;
    rateCount = 0;
  }
  body.dataset.frames = String(frames);
  body.dataset.messages = String(messageCount);
  body.dataset.streamTimeS = (Number(streamTimeNs) * 1e-9).toFixed(3);
  body.dataset.meshes = String(countMeshes());
  requestAnimationFrame(frame);
}
connect();
requestAnimationFrame(frame);
