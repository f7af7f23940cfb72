// The 3D view (three.js): scan points, meshes placed by 4 x 4 poses, the hand's links, contacts
// with their normals. Units are the API's: metres, z up as the release's frames have it.
import * as THREE from 'three';
import { OrbitControls } from './OrbitControls.js';

// The colours of capgrasp-render's grasp pictures (views/grasp_render.h).
export const COLOURS = {
  object: 0xb8b8b8,
  palm: 0x4d6b9e,
  fingers: [0xe08a2a, 0x3d9e4a, 0x8a4fb0, 0xc4b13a],
  contact: 0xe60d0d,
  scan: 0xd03020,
};

// A 4 x 4 row-major array of 16 -> Matrix4.
export function matrixFrom16(m) {
  return new THREE.Matrix4().set(...m);
}

// {position_m, orientation_xyzw} -> Matrix4.
export function matrixFromPose(pose) {
  const [x, y, z] = pose.position_m;
  const [qx, qy, qz, qw] = pose.orientation_xyzw;
  return new THREE.Matrix4().compose(
    new THREE.Vector3(x, y, z),
    new THREE.Quaternion(qx, qy, qz, qw),
    new THREE.Vector3(1, 1, 1),
  );
}

export function geometryFrom(part) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(part.positions, 3));
  g.setIndex(new THREE.BufferAttribute(part.indices, 1));
  g.computeBoundingSphere();
  return g;
}

export class View3D {
  constructor(canvas) {
    this.canvas = canvas;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xf4f5f7);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.001, 100);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(0.5, -0.5, 0.4);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener('change', () => this.render());
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(1, -1, 2);
    this.scene.add(sun);
    this.content = new THREE.Group();
    this.scene.add(this.content);
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
  }

  resize() {
    const w = this.canvas.clientWidth || 1;
    const h = this.canvas.clientHeight || 1;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }

  clear() {
    this.content.traverse((o) => {
      if (o.material) o.material.dispose();
    });
    this.content.clear();
  }

  // A group that later calls fill; cleared with the rest.
  group() {
    const g = new THREE.Group();
    this.content.add(g);
    return g;
  }

  addPoints(flat, colour = COLOURS.scan, size = 3, parent = this.content) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(flat), 3));
    const points = new THREE.Points(
      g,
      new THREE.PointsMaterial({ color: colour, size, sizeAttenuation: false }),
    );
    parent.add(points);
    return points;
  }

  // geometry at `matrix` (Matrix4) scaled by `scale` about its origin first.
  addMesh(geometry, matrix, { colour = COLOURS.object, opacity = 1, scale = 1, parent = this.content } = {}) {
    const material = new THREE.MeshStandardMaterial({
      color: colour,
      flatShading: true,
      transparent: opacity < 1,
      opacity,
      depthWrite: opacity >= 1,
      side: THREE.DoubleSide,
      roughness: 0.8,
    });
    const mesh = new THREE.Mesh(geometry, material);
    mesh.matrixAutoUpdate = false;
    mesh.matrix.copy(matrix).multiply(new THREE.Matrix4().makeScale(scale, scale, scale));
    parent.add(mesh);
    return mesh;
  }

  // contacts [{position_m, normal}] (normal into the object): spheres and 1 cm normals.
  addContacts(contacts, matrix = new THREE.Matrix4(), parent = this.content, radius = 0.003) {
    const group = new THREE.Group();
    group.matrixAutoUpdate = false;
    group.matrix.copy(matrix);
    const sphere = new THREE.SphereGeometry(radius, 12, 8);
    const material = new THREE.MeshStandardMaterial({ color: COLOURS.contact });
    const lines = [];
    for (const c of contacts) {
      const p = new THREE.Vector3(...c.position_m);
      const s = new THREE.Mesh(sphere, material);
      s.position.copy(p);
      group.add(s);
      const n = new THREE.Vector3(...c.normal);
      lines.push(p.clone().addScaledVector(n, -0.012), p.clone().addScaledVector(n, 0.004));
    }
    const lg = new THREE.BufferGeometry().setFromPoints(lines);
    group.add(new THREE.LineSegments(lg, new THREE.LineBasicMaterial({ color: COLOURS.contact })));
    parent.add(group);
    return group;
  }

  // Frames the camera on a box (THREE.Box3) seen from `direction` (towards the camera).
  frame(box, direction = new THREE.Vector3(1, -1, 0.8)) {
    if (box.isEmpty()) return;
    const centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 0.01);
    const d = radius / Math.sin((this.camera.fov * Math.PI) / 360);
    this.camera.position.copy(centre).addScaledVector(direction.clone().normalize(), d * 1.1);
    this.camera.near = d / 100;
    this.camera.far = d * 100;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    this.render();
  }

  contentBox(objects = [this.content]) {
    const box = new THREE.Box3();
    for (const o of objects) box.expandByObject(o);
    return box;
  }
}

// The hand: link geometries (GET /v1/hand/links) and each link's colour from the joint tree
// (GET /v1/hand): the palm blue, each chain below one palm joint a finger colour.
export class HandDrawer {
  constructor(handJson, linkParts) {
    this.hand = handJson;
    this.geometries = linkParts.map((p) => (p.positions ? geometryFrom(p) : null));
    const colour = new Array(handJson.links.length).fill(COLOURS.palm);
    let finger = 0;
    for (const j of handJson.joints) {
      if (j.parent_link === handJson.palm_link) colour[j.child_link] = COLOURS.fingers[finger++ % 4];
      else colour[j.child_link] = colour[j.parent_link];
    }
    this.colours = colour;
  }

  // poses: 16 numbers per link (link -> the frame of `parent`).
  draw(view, poses, { opacity = 1, parent = view.content } = {}) {
    const group = new THREE.Group();
    poses.forEach((m, i) => {
      if (!this.geometries[i]) return;
      view.addMesh(this.geometries[i], matrixFrom16(m), { colour: this.colours[i], opacity, parent: group });
    });
    parent.add(group);
    return group;
  }
}
