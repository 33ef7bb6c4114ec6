// The practice scene of the simulated follower, drawn from its channels (frame S = the follower
// scene, z up, m; the message definitions are msg/msg/InstrumentState.msg, PracticeObjects.msg
// and TissueState.msg):
//   /openmaster/<side>/follower/instrument  the wrist and jaws beyond each shaft end, grip point
//   /openmaster/scene/objects               board, target zone, cube pieces
//   /openmaster/scene/tissue                liver bed (rigid ellipsoid) and the soft sac
// Everything hangs under one group whose transform is S → page (the page's world frame, where
// the console arms stand at the origin). Messages are only stored when they arrive; update()
// applies the newest ones to meshes made once (pools grow only when a message has more pieces or
// elements than any before), so the 100-Hz path allocates nothing of its own.
//
// Colours are picked to be told apart by pixel tests (tests/live/live_js/practice_check.mjs):
// jaws cyan, pieces yellow, sac pink (→ red with tissue force), grip marker magenta; the board,
// bed and table are muted so that none of them reads as one of those.
import * as THREE from "three";

export const SIDES = ["right", "left"];

// Instrument geometry (m), as in the simulated instrument (src/sim/practice_scene.hpp): each jaw
// is a blade hinged at the yaw axis, which is WRIST_LINK past the shaft end; the grip point is
// GRIP_FRACTION along the jaws.
const JAW_LENGTH = 0.02;
const JAW_HALF_WIDTH = 0.0022;
const JAW_HALF_THICKNESS = 0.0008;
const GRIP_FRACTION = 0.6;
const WRIST_RADIUS = 0.0025;

export const COLORS = {
  jaw: 0x20d8e8, // cyan
  jawTouch: 0xff8020, // emissive tint while touching the other instrument
  wrist: 0x59626c,
  grip: 0xe040ff, // magenta
  piece: 0xf0e020, // yellow
  pieceHeld: 0x705800, // emissive tint of a held piece
  board: 0x9aa1a8,
  targetEmpty: 0x6f7f90,
  targetHit: 0x30e060, // green
  bed: 0x7a4a30, // liver brown (green above blue: never "pink")
  sac: 0xe58fa5, // pink
  sacForce: 0xff2040, // the sac at the force threshold
  table: 0x46505a,
};

// Default endoscope: a third port between the two trocars, above the task area (S, m), looking
// at the midpoint of the board and the sac once both are known.
const ENDOSCOPE_EYE = [-0.03, 0.0, 1.02];
const ENDOSCOPE_LOOK = [0.065, 0.0075, 0.805];

const std = (color, extra = {}) =>
  new THREE.MeshStandardMaterial({ color, metalness: 0.1, roughness: 0.6, ...extra });

export class PracticeScene {
  // sToPage: the translation S → page, m (S is rotated by nothing: both frames are z up).
  constructor({ sToPage = [1.4, 0, -0.75] } = {}) {
    this.group = new THREE.Group();
    this.group.name = "practice";
    this.group.position.set(...sToPage);
    this.group.visible = false;
    this.group.updateMatrixWorld(true);

    // Newest messages (decoded objects), applied by update().
    this.latest = { right: null, left: null, objects: null, tissue: null };
    this.dirty = { right: false, left: false, objects: false, tissue: false };
    // What update() last drew, for the page's readouts and tests.
    this.stats = {
      instruments: 0, pieces: 0, elements: 0, piecesInTarget: 0, tissueForceMax: 0,
      forceThreshold: 0, maxDisplacement: 0, retractionTarget: 0,
    };

    // Scratch objects reused on every update.
    this._v = new THREE.Vector3();
    this._w = new THREE.Vector3();
    this._q = new THREE.Quaternion();
    this._m = new THREE.Matrix4();
    this._d = new THREE.Vector3();
    this._up = new THREE.Vector3(0, 1, 0);
    this._baseColor = { sac: new THREE.Color(COLORS.sac), force: new THREE.Color(COLORS.sacForce) };

    this._buildStatic();
    this.instruments = Object.fromEntries(SIDES.map((s) => [s, this._buildInstrument()]));
    this.pieces = []; // {mesh, material}
    this._pieceGeometry = new THREE.BoxGeometry(1, 1, 1);
    this._sacGeometry = new THREE.SphereGeometry(1, 14, 10);
    this._sacMaterial = std(COLORS.sac, { roughness: 0.45 });
    this.sac = null; // InstancedMesh, made at the first tissue message (capacity = element count)

    this.endoscopeCamera = new THREE.PerspectiveCamera(65, 4 / 3, 0.005, 3);
    this.endoscopeCamera.name = "endoscope";
    this.group.add(this.endoscopeCamera);
    this._aimed = false;
    this.aimEndoscope(ENDOSCOPE_EYE, ENDOSCOPE_LOOK);
  }

  get present() {
    return this.group.visible;
  }

  // -- message intake (no drawing here) -------------------------------------------------------
  setInstrument(side, msg) {
    this.latest[side] = msg;
    this.dirty[side] = true;
  }
  setObjects(msg) {
    this.latest.objects = msg;
    this.dirty.objects = true;
  }
  setTissue(msg) {
    this.latest.tissue = msg;
    this.dirty.tissue = true;
  }

  // Places `obj` (an FR3 root, frame F) at the arm's base pose from its instrument message:
  // page ← S (this group) ← F (translation base_position, rotation base_yaw about z). Returns
  // false while no instrument message of that side has arrived.
  placeBase(side, obj) {
    const m = this.latest[side];
    // (An InstrumentState without the base fields, from an older recording, leaves F where it is.)
    if (!m || !m.base_position || typeof m.base_yaw !== "number") return false;
    this._q.setFromAxisAngle(this._w.set(0, 0, 1), m.base_yaw);
    this._m.compose(this._v.fromArray(m.base_position), this._q, this._w.set(1, 1, 1));
    this._m.premultiply(this.group.matrixWorld);
    this._m.decompose(obj.position, obj.quaternion, obj.scale);
    return true;
  }

  // A point given in page (world) coordinates, in S (m), into `out`.
  pageToS(p, out) {
    return this.group.worldToLocal(out.copy(p));
  }

  // The endoscope's pose: eye and look-at point in S (m), z up in the image.
  aimEndoscope(eye, look) {
    const cam = this.endoscopeCamera;
    cam.position.fromArray(eye);
    this._m.lookAt(cam.position, this._v.fromArray(look), this._w.set(0, 0, 1));
    cam.quaternion.setFromRotationMatrix(this._m);
    cam.updateMatrixWorld(true);
    this.endoscopeLook = [...look];
  }

  // -- drawing --------------------------------------------------------------------------------
  // Applies the newest messages to the meshes; returns whether any practice data were seen.
  update() {
    for (const side of SIDES) {
      if (this.dirty[side]) this._drawInstrument(side, this.latest[side]);
      this.dirty[side] = false;
    }
    if (this.dirty.objects) this._drawObjects(this.latest.objects);
    if (this.dirty.tissue) this._drawTissue(this.latest.tissue);
    this.dirty.objects = this.dirty.tissue = false;

    const s = this.stats;
    s.instruments = SIDES.filter((side) => this.instruments[side].root.visible).length;
    s.tissueForceMax = Math.max(0, this.latest.right?.tissue_force ?? 0, this.latest.left?.tissue_force ?? 0);
    this._tintSac();
    // Aim the endoscope at the middle of the board and the sac once both are known (it is held
    // still after that, like a scope in its port).
    if (!this._aimed && this.latest.objects && this.latest.tissue && this.sac) {
      const b = this.latest.objects.board_center;
      const c = this._sacCentre;
      this.aimEndoscope(ENDOSCOPE_EYE, [(b[0] + c.x) / 2, (b[1] + c.y) / 2, (b[2] + c.z) / 2]);
      this._aimed = true;
    }
    const any = s.instruments > 0 || !!this.latest.objects || !!this.latest.tissue;
    this.group.visible = any;
    return any;
  }

  _buildStatic() {
    // Table top (S z = 0.75 m, drawn 2 mm lower so the page's grid at that height stays on top).
    this.table = new THREE.Mesh(new THREE.BoxGeometry(0.6, 1.5, 0.03), std(COLORS.table, { roughness: 0.9 }));
    this.table.position.set(0.05, 0, 0.748 - 0.015);
    this.board = new THREE.Mesh(new THREE.BoxGeometry(1, 1, 1), std(COLORS.board, { roughness: 0.8 }));
    this.board.visible = false;
    // Target zone: a disc lying 0.3 mm on the board top, pulled forward in depth against
    // z-fighting; scaled by the zone radius.
    this.targetMaterial = new THREE.MeshStandardMaterial({
      color: COLORS.targetEmpty, roughness: 0.7, polygonOffset: true, polygonOffsetFactor: -2,
      polygonOffsetUnits: -4, side: THREE.DoubleSide,
    });
    this.target = new THREE.Mesh(new THREE.CircleGeometry(1, 40), this.targetMaterial);
    this.target.visible = false;
    this.bed = new THREE.Mesh(new THREE.SphereGeometry(1, 36, 18), std(COLORS.bed, { roughness: 0.7 }));
    this.bed.visible = false;
    this.group.add(this.table, this.board, this.target, this.bed);
  }

  _buildInstrument() {
    const root = new THREE.Group();
    root.visible = false;
    // Wrist link: a cylinder (unit height along y) stretched from the shaft end to the yaw axis.
    const wrist = new THREE.Mesh(
      new THREE.CylinderGeometry(WRIST_RADIUS, WRIST_RADIUS, 1, 12),
      std(COLORS.wrist, { metalness: 0.6, roughness: 0.35 }),
    );
    // The jaw frame sits at the yaw axis, oriented by jaw_orientation; each blade turns about its
    // y (the yaw axis): jaw a by +jaw_a (its tip towards +x), jaw b by −jaw_b (towards −x).
    const jawFrame = new THREE.Group();
    const jawMaterial = std(COLORS.jaw, { metalness: 0.3, roughness: 0.4, emissive: 0x000000 });
    const blade = (sign) => {
      const g = new THREE.BoxGeometry(2 * JAW_HALF_THICKNESS, 2 * JAW_HALF_WIDTH, JAW_LENGTH);
      // Inner face on the hinge plane x = 0, blade from the hinge (z = 0) to its tip (z = L).
      g.translate(sign * JAW_HALF_THICKNESS, 0, JAW_LENGTH / 2);
      const hinge = new THREE.Group();
      hinge.add(new THREE.Mesh(g, jawMaterial));
      jawFrame.add(hinge);
      return hinge;
    };
    const jawA = blade(+1);
    const jawB = blade(-1);
    const pin = new THREE.Mesh(
      new THREE.CylinderGeometry(0.0014, 0.0014, 2 * JAW_HALF_WIDTH + 0.001, 10),
      std(COLORS.wrist, { metalness: 0.6 }),
    );
    jawFrame.add(pin); // cylinder axis is y: along the yaw axis
    const grip = new THREE.Mesh(new THREE.SphereGeometry(0.0015, 12, 8), new THREE.MeshBasicMaterial({ color: COLORS.grip }));
    root.add(wrist, jawFrame, grip);
    this.group.add(root);
    return { root, wrist, jawFrame, jawA, jawB, grip, jawMaterial, wristLinkM: 0 };
  }

  _drawInstrument(side, m) {
    const ins = this.instruments[side];
    const v = this._v;
    const hinge = this._w;
    this._q.set(m.jaw_orientation[0], m.jaw_orientation[1], m.jaw_orientation[2], m.jaw_orientation[3]).normalize();
    // The yaw axis (hinge) is GRIP_FRACTION·L back from the grip point along the jaw frame's z.
    v.set(0, 0, 1).applyQuaternion(this._q);
    hinge.fromArray(m.grip_position).addScaledVector(v, -GRIP_FRACTION * JAW_LENGTH);
    ins.jawFrame.position.copy(hinge);
    ins.jawFrame.quaternion.copy(this._q);
    ins.jawA.rotation.y = m.jaw_a;
    ins.jawB.rotation.y = -m.jaw_b;
    ins.grip.position.fromArray(m.grip_position);
    // Wrist link from the shaft end to the hinge.
    v.fromArray(m.shaft_end);
    ins.wristLinkM = stretchBetween(ins.wrist, v, hinge, this._up, this._d);
    ins.jawMaterial.emissive.set(m.touches_other_instrument ? COLORS.jawTouch : 0x000000);
    ins.jawMaterial.emissiveIntensity = m.touches_other_instrument ? 0.35 : 0;
    ins.root.visible = true;
  }

  _drawObjects(m) {
    const [bx, by, bz] = m.board_center;
    const [hx, hy] = m.board_half_size;
    // The board stands on the table (S z 0.75 m) up to its top at board_center z.
    const thick = Math.max(0.004, bz - 0.75);
    this.board.scale.set(2 * hx, 2 * hy, thick);
    this.board.position.set(bx, by, bz - thick / 2);
    this.board.visible = true;
    this.target.position.set(m.target_center[0], m.target_center[1], bz + 0.0003);
    this.target.scale.setScalar(m.target_radius);
    this.target.visible = true;

    const n = Math.floor(m.piece_position.length / 3);
    while (this.pieces.length < n) {
      const material = std(COLORS.piece, { roughness: 0.5, emissive: 0x000000 });
      const mesh = new THREE.Mesh(this._pieceGeometry, material);
      this.group.add(mesh);
      this.pieces.push({ mesh, material });
    }
    const heldR = this.latest.right?.held_piece ?? -1;
    const heldL = this.latest.left?.held_piece ?? -1;
    let inTarget = 0;
    for (let i = 0; i < this.pieces.length; ++i) {
      const p = this.pieces[i];
      p.mesh.visible = i < n;
      if (i >= n) continue;
      p.mesh.position.set(m.piece_position[3 * i], m.piece_position[3 * i + 1], m.piece_position[3 * i + 2]);
      const o = m.piece_orientation;
      if (o.length >= 4 * (i + 1)) p.mesh.quaternion.set(o[4 * i], o[4 * i + 1], o[4 * i + 2], o[4 * i + 3]).normalize();
      p.mesh.scale.setScalar(2 * m.piece_half_size);
      p.material.emissive.set(i === heldR || i === heldL ? COLORS.pieceHeld : 0x000000);
      if (m.piece_in_target[i]) inTarget += 1;
    }
    this.targetMaterial.color.set(inTarget > 0 ? COLORS.targetHit : COLORS.targetEmpty);
    this.stats.pieces = n;
    this.stats.piecesInTarget = inTarget;
  }

  _drawTissue(m) {
    this.bed.position.fromArray(m.bed_center);
    this.bed.scale.fromArray(m.bed_radii);
    this.bed.visible = true;
    const e = m.element_position;
    const n = Math.floor(e.length / 3);
    if (!this.sac || this.sac.instanceMatrix.count < n) {
      if (this.sac) {
        this.group.remove(this.sac);
        this.sac.dispose();
      }
      this.sac = new THREE.InstancedMesh(this._sacGeometry, this._sacMaterial, Math.max(n, 1));
      this.sac.name = "sac";
      // Elements move every message; skip the cached bounding sphere (the sac is always small).
      this.sac.frustumCulled = false;
      this.group.add(this.sac);
      this._sacCentre = new THREE.Vector3();
    }
    const r = m.element_radius;
    const c = this._sacCentre.set(0, 0, 0);
    for (let i = 0; i < n; ++i) {
      this._m.makeScale(r, r, r).setPosition(e[3 * i], e[3 * i + 1], e[3 * i + 2]);
      this.sac.setMatrixAt(i, this._m);
      c.x += e[3 * i];
      c.y += e[3 * i + 1];
      c.z += e[3 * i + 2];
    }
    if (n > 0) c.multiplyScalar(1 / n);
    this.sac.count = n;
    this.sac.instanceMatrix.needsUpdate = true;
    const s = this.stats;
    s.elements = n;
    s.forceThreshold = m.force_threshold;
    s.maxDisplacement = m.max_displacement;
    s.retractionTarget = m.retraction_target;
  }

  // Sac colour: pink, towards red as the larger instrument tissue force nears the threshold.
  _tintSac() {
    const s = this.stats;
    const t = s.forceThreshold > 0 ? Math.min(1, Math.max(0, s.tissueForceMax / s.forceThreshold)) : 0;
    this._sacMaterial.color.lerpColors(this._baseColor.sac, this._baseColor.force, t);
    this._sacMaterial.emissive.setRGB(0.35 * t * t, 0, 0);
  }
}

// Stretches `mesh` (a unit-height cylinder along its y) from a to b; returns |b − a| (m).
// `up` (0, 1, 0) and `dir` are caller-owned vectors so nothing is allocated.
function stretchBetween(mesh, a, b, up, dir) {
  dir.subVectors(b, a);
  const len = dir.length();
  mesh.visible = len > 1e-6;
  if (!mesh.visible) return len;
  mesh.position.addVectors(a, b).multiplyScalar(0.5);
  mesh.scale.set(1, len, 1);
  mesh.quaternion.setFromUnitVectors(up, dir.multiplyScalar(1 / len));
  return len;
}

// The endoscope view: a second WebGLRenderer (its own canvas in `container`, made on first use so
// that a bench session never opens a second WebGL context) drawing the page's scene from the
// practice scene's endoscope camera. preserveDrawingBuffer keeps the pixels readable by tests.
export class EndoscopeView {
  constructor(container, scene, camera) {
    this.container = container;
    this.scene = scene;
    this.camera = camera;
    this.renderer = null;
    this.frames = 0;
    this.size = [0, 0];
  }

  show() {
    if (!this.renderer) {
      // alpha: a canvas layer flagged opaque lets Chromium's compositor cull the free view's
      // canvas under it, which with software GL was seen culled at the vertically mirrored place
      // (a blank box at the top of the free view); the scene's background still fills every pixel.
      this.renderer = new THREE.WebGLRenderer({ antialias: false, alpha: true, preserveDrawingBuffer: true });
      this.renderer.setPixelRatio(window.devicePixelRatio);
      this.container.prepend(this.renderer.domElement);
    }
    this.container.hidden = false;
  }

  render() {
    if (!this.renderer || this.container.hidden) return false;
    const w = this.container.clientWidth || 320;
    const h = this.container.clientHeight || 240;
    if (w !== this.size[0] || h !== this.size[1]) {
      this.renderer.setSize(w, h);
      this.camera.aspect = w / h;
      this.camera.updateProjectionMatrix();
      this.size = [w, h];
    }
    this.renderer.render(this.scene, this.camera);
    this.frames += 1;
    return true;
  }
}
