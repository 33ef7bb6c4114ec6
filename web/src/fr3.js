// FR3 follower drawn from its modified-DH chain (Craig): per joint
// T = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i) TransZ(d_i), then the flange (d 0.107 m).
// Links are drawn as cylinders between successive frame origins; the instrument as a shaft from
// the flange to the measured tip (follower_state.tip, in the follower base frame F).
import * as THREE from "three";

const DH = [
  // a (m), d (m), alpha (rad)
  [0, 0.333, 0],
  [0, 0, -Math.PI / 2],
  [0, 0.316, Math.PI / 2],
  [0.0825, 0, Math.PI / 2],
  [-0.0825, 0.384, -Math.PI / 2],
  [0, 0, Math.PI / 2],
  [0.088, 0, Math.PI / 2],
];
const FLANGE_D = 0.107;

export class Fr3 {
  constructor(color) {
    this.root = new THREE.Group();
    this.material = new THREE.MeshStandardMaterial({ color, metalness: 0.3, roughness: 0.5 });
    this.frames = [];
    let parent = this.root;
    for (const [a, d, alpha] of DH) {
      const fixed = new THREE.Group();
      fixed.matrixAutoUpdate = false;
      fixed.matrix.makeRotationX(alpha).multiply(new THREE.Matrix4().makeTranslation(a, 0, 0));
      const rot = new THREE.Group();
      const off = new THREE.Group();
      off.position.z = d;
      fixed.add(rot);
      rot.add(off);
      parent.add(fixed);
      this.frames.push({ rot, off });
      parent = off;
    }
    this.flange = new THREE.Group();
    this.flange.position.z = FLANGE_D;
    parent.add(this.flange);
    const base = new THREE.Mesh(new THREE.CylinderGeometry(0.09, 0.1, 0.06, 24), this.material);
    base.rotation.x = Math.PI / 2;
    base.position.z = 0.03;
    this.root.add(base);
    this.bones = [];
    for (let i = 0; i < DH.length + 1; ++i) {
      const bone = new THREE.Mesh(new THREE.CylinderGeometry(0.045, 0.045, 1, 16), this.material);
      const joint = new THREE.Mesh(new THREE.SphereGeometry(0.055, 16, 12), this.material);
      this.root.add(bone, joint);
      this.bones.push({ bone, joint });
    }
    const shaftMat = new THREE.MeshStandardMaterial({ color: 0x999999, metalness: 0.8, roughness: 0.3 });
    this.shaft = new THREE.Mesh(new THREE.CylinderGeometry(0.004, 0.004, 1, 10), shaftMat);
    this.tip = new THREE.Mesh(new THREE.SphereGeometry(0.01, 12, 8), new THREE.MeshStandardMaterial({ color: 0x33ee66 }));
    this.target = new THREE.Mesh(new THREE.SphereGeometry(0.007, 12, 8), new THREE.MeshStandardMaterial({ color: 0xee3344 }));
    this.shaft.visible = this.tip.visible = this.target.visible = false;
    this.root.add(this.shaft, this.tip, this.target);
    // The tip and target spheres; the practice scene turns them off (its jaws mark the tip).
    this.markers = true;
    this.setJoints([0, -Math.PI / 4, 0, -3 * Math.PI / 4, 0, Math.PI / 2, Math.PI / 4]);
  }

  setJoints(q) {
    q.forEach((v, i) => {
      if (this.frames[i]) this.frames[i].rot.rotation.z = v;
    });
    this.root.updateMatrixWorld(true);
    const pts = [new THREE.Vector3()];
    for (const f of this.frames) pts.push(this.local(f.off));
    pts.push(this.local(this.flange));
    for (let i = 0; i < this.bones.length; ++i) {
      placeBetween(this.bones[i].bone, pts[i], pts[i + 1]);
      this.bones[i].joint.position.copy(pts[i + 1]);
    }
    this.flangePos = pts[pts.length - 1];
  }

  setTip(tip, target) {
    const t = new THREE.Vector3(...tip);
    this.tip.position.copy(t);
    this.target.position.set(...target);
    this.tip.visible = this.target.visible = this.markers;
    if (this.flangePos) {
      placeBetween(this.shaft, this.flangePos, t);
      this.shaft.visible = true;
    }
  }

  local(obj) {
    return this.root.worldToLocal(obj.getWorldPosition(new THREE.Vector3()));
  }
}

function placeBetween(mesh, a, b) {
  const d = new THREE.Vector3().subVectors(b, a);
  const len = d.length();
  mesh.visible = len > 1e-6;
  if (!mesh.visible) return;
  mesh.position.copy(a).addScaledVector(d, 0.5);
  mesh.scale.set(1, len, 1);
  mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.normalize());
}
