// Minimal URDF reader for the page: links with box/cylinder/sphere visuals, joints with origin
// (xyz, rpy) and axis. instantiate() builds a THREE.Group tree whose joint angles can be set.
import * as THREE from "three";

const nums = (s, n) => {
  const v = (s ?? "").trim().split(/\s+/).filter(Boolean).map(Number);
  return v.length === n ? v : new Array(n).fill(0);
};

function origin(el) {
  const o = el?.querySelector(":scope > origin");
  return { xyz: nums(o?.getAttribute("xyz"), 3), rpy: nums(o?.getAttribute("rpy"), 3) };
}

function place(obj, o) {
  obj.position.set(...o.xyz);
  // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
  obj.rotation.set(o.rpy[0], o.rpy[1], o.rpy[2], "ZYX");
}

export async function loadUrdf(url) {
  const res = await fetch(url);
  if (!res.ok) throw new Error(`${url}: HTTP ${res.status}`);
  const doc = new DOMParser().parseFromString(await res.text(), "application/xml");
  if (doc.querySelector("parsererror")) throw new Error(`${url}: not XML`);
  const links = new Map();
  for (const l of doc.querySelectorAll("robot > link")) {
    const visuals = [];
    for (const v of l.querySelectorAll(":scope > visual")) {
      const g = v.querySelector("geometry > *");
      if (!g) continue;
      visuals.push({ origin: origin(v), type: g.tagName, attrs: Object.fromEntries([...g.attributes].map((a) => [a.name, a.value])) });
    }
    links.set(l.getAttribute("name"), visuals);
  }
  const joints = [...doc.querySelectorAll("robot > joint")].map((j) => ({
    name: j.getAttribute("name"),
    type: j.getAttribute("type"),
    parent: j.querySelector("parent").getAttribute("link"),
    child: j.querySelector("child").getAttribute("link"),
    origin: origin(j),
    axis: nums(j.querySelector("axis")?.getAttribute("xyz") ?? "1 0 0", 3),
  }));
  const children = new Set(joints.map((j) => j.child));
  const rootLink = [...links.keys()].find((n) => !children.has(n));
  const movable = joints.filter((j) => j.type === "revolute" || j.type === "continuous" || j.type === "prismatic");

  function instantiate(color) {
    const material = new THREE.MeshStandardMaterial({ color, metalness: 0.2, roughness: 0.6 });
    const motion = new Map();
    let deepest = { depth: -1, group: null };
    function buildLink(name, depth) {
      const group = new THREE.Group();
      group.name = name;
      for (const v of links.get(name) ?? []) {
        let geo = null;
        let alongZ = false;
        if (v.type === "box") geo = new THREE.BoxGeometry(...nums(v.attrs.size, 3));
        else if (v.type === "cylinder") {
          geo = new THREE.CylinderGeometry(Number(v.attrs.radius), Number(v.attrs.radius), Number(v.attrs.length), 20);
          alongZ = true;
        } else if (v.type === "sphere") geo = new THREE.SphereGeometry(Number(v.attrs.radius), 16, 12);
        else geo = new THREE.SphereGeometry(0.015, 8, 6); // meshes are not loaded: a marker
        const holder = new THREE.Group();
        place(holder, v.origin);
        const mesh = new THREE.Mesh(geo, material);
        if (alongZ) mesh.rotation.x = Math.PI / 2; // three's cylinder axis is y, URDF's is z
        holder.add(mesh);
        group.add(holder);
      }
      if (depth > deepest.depth) deepest = { depth, group };
      for (const j of joints.filter((x) => x.parent === name)) {
        const fixed = new THREE.Group();
        place(fixed, j.origin);
        const moving = new THREE.Group();
        fixed.add(moving);
        moving.add(buildLink(j.child, depth + 1));
        group.add(fixed);
        if (j.type !== "fixed") motion.set(j.name, { group: moving, joint: j });
      }
      return group;
    }
    const root = buildLink(rootLink, 0);
    const axisVec = (j) => new THREE.Vector3(...j.axis).normalize();
    return {
      root,
      tool: deepest.group,
      setJoints(names, positions) {
        positions.forEach((q, i) => {
          const m = motion.get(names?.[i]) ?? motion.get(movable[i]?.name);
          if (!m) return;
          if (m.joint.type === "prismatic") m.group.position.copy(axisVec(m.joint).multiplyScalar(q));
          else m.group.quaternion.setFromAxisAngle(axisVec(m.joint), q);
        });
      },
    };
  }
  return { jointNames: movable.map((j) => j.name), instantiate };
}
