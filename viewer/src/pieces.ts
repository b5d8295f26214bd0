/**
 * Fragments in the scene. A `Piece` is one fragment: its render meshes (from its GLB, so
 * the source materials and textures come along; the interior material `cleave:interior`
 * is recognised), its metadata, its rigid body and where that body started. The piece's
 * group frame is the mesh frame: the group is placed so that the fragment's centre of mass
 * sits where its body is (plus the exploded-view offset).
 */

import { bodyFromMeta, bodyFromNode, type BodySpec, type Quat, type Vec3 } from "./bodies.js";
import type { Pose } from "./physics.js";
import { GLTFLoader, THREE, type GLTF, type RAPIER } from "./vendor.js";

export const INTERIOR_MATERIAL = "cleave:interior";
/** Render layer of helper lines (shapes, hulls, sites): drawn, never hit by clicks. */
export const HELPER_LAYER = 1;
export const INTERIOR_HIGHLIGHT = new THREE.Color(0xff6a1a);

export class Piece {
  readonly group = new THREE.Group();
  body: RAPIER.RigidBody | null = null;
  shapeLines: THREE.Group | null = null;
  /** The fragment's own GLB, when it came alone (a FRAG frame). */
  gltf: GLTF | null = null;
  /** Where the body started (world frame). */
  spawn: Pose;
  /** Fixed offset of the exploded view per unit of explosion (world frame). */
  readonly explodeDirection = new THREE.Vector3();

  constructor(
    readonly id: string,
    readonly meta: Record<string, unknown>,
    readonly spec: BodySpec | null,
    content: THREE.Object3D,
  ) {
    this.group.matrixAutoUpdate = false;
    this.group.userData["cleavePiece"] = this;
    this.group.name = id;
    this.group.add(content);
    const com = spec?.com ?? centreOf(content);
    this.spawn = {
      position: com,
      rotation: [0, 0, 0, 1],
      linearVelocity: spec?.linearVelocity ?? [0, 0, 0],
      angularVelocity: spec?.angularVelocity ?? [0, 0, 0],
    };
    content.traverse((object) => {
      const mesh = object as THREE.Mesh;
      if (!mesh.isMesh) return;
      const material = mesh.material as THREE.MeshStandardMaterial;
      mesh.userData["interior"] = material.name === INTERIOR_MATERIAL;
      mesh.userData["color"] = material.color?.clone();
    });
  }

  /** The centre of mass in the mesh frame. */
  get com(): Vec3 {
    return this.spec?.com ?? this.spawn.position;
  }

  /** The body's pose now (or the spawn pose without a body). */
  pose(): { position: THREE.Vector3; rotation: THREE.Quaternion } {
    if (this.body === null) {
      return {
        position: new THREE.Vector3(...this.spawn.position),
        rotation: new THREE.Quaternion(...this.spawn.rotation),
      };
    }
    const t = this.body.translation();
    const r = this.body.rotation();
    return { position: new THREE.Vector3(t.x, t.y, t.z), rotation: new THREE.Quaternion(r.x, r.y, r.z, r.w) };
  }

  /** The body's linear and angular velocity now (or the spawn velocities). */
  velocity(): [THREE.Vector3, THREE.Vector3] {
    if (this.body === null) {
      return [new THREE.Vector3(...this.spawn.linearVelocity), new THREE.Vector3(...this.spawn.angularVelocity)];
    }
    const v = this.body.linvel();
    const w = this.body.angvel();
    return [new THREE.Vector3(v.x, v.y, v.z), new THREE.Vector3(w.x, w.y, w.z)];
  }

  /** Place the group: T(body position + explosion) · R(body rotation) · T(−centre of mass). */
  sync(explode: number): void {
    const { position, rotation } = this.pose();
    position.addScaledVector(this.explodeDirection, explode);
    const shift = new THREE.Matrix4().makeTranslation(...(this.com.map((c) => -c) as Vec3));
    this.group.matrix.compose(position, rotation, new THREE.Vector3(1, 1, 1)).multiply(shift);
    this.group.matrixWorldNeedsUpdate = true;
  }

  /** Tint the interior (cut) faces vividly, or give them back their own colour. */
  highlightInterior(on: boolean): void {
    this.group.traverse((object) => {
      const mesh = object as THREE.Mesh;
      if (!mesh.isMesh || mesh.userData["interior"] !== true) return;
      const material = mesh.material as THREE.MeshStandardMaterial;
      const own = mesh.userData["color"] as THREE.Color | undefined;
      if (on) material.color.copy(INTERIOR_HIGHLIGHT);
      else if (own !== undefined) material.color.copy(own);
    });
  }

  /** Show or hide the collision shapes as wireframes (one colour per shape). */
  showShapes(on: boolean): void {
    if (on && this.shapeLines === null && this.spec !== null) {
      this.shapeLines = shapeWireframes(this.spec);
      this.group.add(this.shapeLines);
    }
    if (this.shapeLines !== null) this.shapeLines.visible = on;
  }

  /** Release GPU resources. */
  dispose(): void {
    disposeObject(this.group);
  }
}

/** Release the geometries, materials and textures under `root`. */
export function disposeObject(root: THREE.Object3D): void {
  root.traverse((object) => {
    const mesh = object as THREE.Mesh;
    mesh.geometry?.dispose();
    const list = mesh.material === undefined ? [] : Array.isArray(mesh.material) ? mesh.material : [mesh.material];
    for (const material of list) {
      for (const value of Object.values(material)) {
        if (value instanceof THREE.Texture) value.dispose();
      }
      material.dispose();
    }
  });
}

function centreOf(object: THREE.Object3D): Vec3 {
  const centre = new THREE.Box3().setFromObject(object).getCenter(new THREE.Vector3());
  return [centre.x, centre.y, centre.z];
}

/** Line segments of every edge of a set of triangles (or the points' hull edges). */
export function edgesOf(points: ArrayLike<number>, triangles: ArrayLike<number> | null): THREE.BufferGeometry {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute(Array.from(points), 3));
  if (triangles !== null) geometry.setIndex(Array.from(triangles));
  const edges = new THREE.EdgesGeometry(geometry, 1);
  geometry.dispose();
  return edges;
}

function shapeWireframes(spec: BodySpec): THREE.Group {
  const group = new THREE.Group();
  group.position.set(...spec.com);
  spec.shapes.forEach((shape, index) => {
    const color = new THREE.Color().setHSL((0.5 + index * 0.618) % 1, 0.9, 0.55);
    const indices = shape.indices.length > 0 ? shape.indices : null;
    const lines = new THREE.LineSegments(edgesOf(shape.points, indices), new THREE.LineBasicMaterial({ color }));
    lines.layers.set(HELPER_LAYER);
    group.add(lines);
  });
  return group;
}

const loader = new GLTFLoader();

export function parseGlb(glb: Uint8Array): Promise<GLTF> {
  const copy = glb.slice().buffer;
  return loader.parseAsync(copy, "");
}

/** The fragment of a FRAG frame: its GLB's scene, its metadata's rigid body. */
export async function pieceFromFrame(meta: Record<string, unknown>, glb: Uint8Array): Promise<Piece> {
  const gltf = await parseGlb(glb);
  let spec = bodyFromMeta(meta);
  if (spec === null || spec.shapes.length === 0) {
    const node = gltf.scene.children[0];
    const fromGlb = node === undefined ? null : await bodyFromNode(gltf, node);
    if (fromGlb !== null) spec = spec === null ? fromGlb : { ...spec, shapes: fromGlb.shapes };
  }
  const piece = new Piece(String(meta["id"]), meta, spec, gltf.scene);
  piece.gltf = gltf;
  return piece;
}

/** Every fragment node of a multi-fragment GLB (a variant): one piece each. */
export async function piecesFromGlb(glb: Uint8Array): Promise<Piece[]> {
  const gltf = await parseGlb(glb);
  const nodes = gltf.scene.children.filter((node) => String(node.userData["id"] ?? "").startsWith("frg_"));
  const pieces: Piece[] = [];
  for (const node of nodes) {
    const spec = await bodyFromNode(gltf, node);
    pieces.push(new Piece(String(node.userData["id"]), { ...node.userData }, spec, node));
  }
  return pieces;
}

/** The spawn pose of a child of `parent` (fractured again) from the child's own numbers. */
export function childPose(parent: Piece, child: Piece): Pose {
  const { position, rotation } = parent.pose();
  const [vP, wP] = parent.velocity();
  const offset = new THREE.Vector3(...child.com).sub(new THREE.Vector3(...parent.com)).applyQuaternion(rotation);
  const at = position.clone().add(offset);
  const omega = wP.clone();
  const lin = new THREE.Vector3(...child.spawn.linearVelocity)
    .applyQuaternion(rotation)
    .add(vP)
    .add(omega.clone().cross(offset));
  const ang = new THREE.Vector3(...child.spawn.angularVelocity).applyQuaternion(rotation).add(omega);
  return {
    position: [at.x, at.y, at.z],
    rotation: [rotation.x, rotation.y, rotation.z, rotation.w] as Quat,
    linearVelocity: [lin.x, lin.y, lin.z],
    angularVelocity: [ang.x, ang.y, ang.z],
  };
}
