/**
 * A fragment's rigid body as Cleave describes it, from whichever source has it:
 *
 * 1. the fracture stream's FRAG metadata (`mass`, `center_of_mass`, `inertia` or its
 *    principal form `inertia_diagonal` + `inertia_orientation`, velocities, and `hulls`:
 *    any number of convex shapes, vertices relative to the centre of mass);
 * 2. a GLB node's `OMI_physics_body` (`motion`) with `OMI_physics_shape` convex shapes on
 *    its collider child nodes (variant GLBs carry their physics only there);
 * 3. a GLB node's `extras` with the same keys as the FRAG metadata (older GLBs).
 *
 * Everything is in the mesh's own frame and units.
 */

import { Fragment, type ConvexShape } from "./api.js";
import { THREE, type GLTF } from "./vendor.js";

export type { ConvexShape };

export type Vec3 = [number, number, number];
export type Quat = [number, number, number, number];


export interface BodySpec {
  mass: number;
  /** Centre of mass, in the mesh frame. */
  com: Vec3;
  /** Principal moments of inertia and the rotation `[x, y, z, w]` of their axes. */
  moments: Vec3;
  frame: Quat;
  linearVelocity: Vec3;
  angularVelocity: Vec3;
  shapes: ConvexShape[];
}

type Json = Record<string, unknown>;

function vec3(value: unknown, fallback: Vec3 = [0, 0, 0]): Vec3 {
  if (!Array.isArray(value) || value.length !== 3) return fallback;
  const out = value.map(Number);
  return out.every(Number.isFinite) ? (out as Vec3) : fallback;
}

function quat(value: unknown): Quat | null {
  if (!Array.isArray(value) || value.length !== 4) return null;
  const out = value.map(Number);
  return out.every(Number.isFinite) ? (out as Quat) : null;
}

/**
 * Principal moments and axes of a symmetric 3×3 tensor (cyclic Jacobi rotations): the
 * axes are the columns of a proper rotation, returned as a quaternion.
 */
export function principal(tensor: number[][]): { moments: Vec3; frame: Quat } {
  const a = [0, 1, 2].map((i) => [0, 1, 2].map((j) => 0.5 * (Number(tensor[i]?.[j]) + Number(tensor[j]?.[i]))));
  const v = [
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1],
  ];
  for (let sweep = 0; sweep < 32; sweep += 1) {
    const off = Math.abs(a[0]![1]!) + Math.abs(a[0]![2]!) + Math.abs(a[1]![2]!);
    const scale = Math.abs(a[0]![0]!) + Math.abs(a[1]![1]!) + Math.abs(a[2]![2]!);
    if (!(off > 1e-15 * scale)) break;
    for (const [p, q] of [
      [0, 1],
      [0, 2],
      [1, 2],
    ] as const) {
      const apq = a[p]![q]!;
      if (apq === 0) continue;
      const theta = (a[q]![q]! - a[p]![p]!) / (2 * apq);
      const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
      const c = 1 / Math.sqrt(t * t + 1);
      const s = t * c;
      for (let k = 0; k < 3; k += 1) {
        const akp = a[k]![p]!;
        const akq = a[k]![q]!;
        a[k]![p] = c * akp - s * akq;
        a[k]![q] = s * akp + c * akq;
      }
      for (let k = 0; k < 3; k += 1) {
        const apk = a[p]![k]!;
        const aqk = a[q]![k]!;
        a[p]![k] = c * apk - s * aqk;
        a[q]![k] = s * apk + c * aqk;
      }
      for (let k = 0; k < 3; k += 1) {
        const vkp = v[k]![p]!;
        const vkq = v[k]![q]!;
        v[k]![p] = c * vkp - s * vkq;
        v[k]![q] = s * vkp + c * vkq;
      }
    }
  }
  const m = new THREE.Matrix4().set(
    v[0]![0]!, v[0]![1]!, v[0]![2]!, 0,
    v[1]![0]!, v[1]![1]!, v[1]![2]!, 0,
    v[2]![0]!, v[2]![1]!, v[2]![2]!, 0,
    0, 0, 0, 1,
  ); // prettier-ignore
  if (m.determinant() < 0) {
    for (const k of [8, 9, 10]) m.elements[k] = -m.elements[k]!;
  }
  const q = new THREE.Quaternion().setFromRotationMatrix(m);
  return { moments: [a[0]![0]!, a[1]![1]!, a[2]![2]!], frame: [q.x, q.y, q.z, q.w] };
}

/** The principal form the metadata gives, else the eigen-decomposition of `inertia`. */
function principalOf(fragment: Fragment): { moments: Vec3; frame: Quat } {
  try {
    return { moments: [...fragment.inertiaDiagonal], frame: [...fragment.inertiaOrientation] };
  } catch {
    return principal((fragment.meta.inertia as number[][] | undefined) ?? []);
  }
}

/**
 * The body described by FRAG metadata or same-keyed GLB extras (read through the
 * TypeScript client's `Fragment`); `null` without a mass or a centre of mass.
 */
export function bodyFromMeta(meta: Json): BodySpec | null {
  const fragment = new Fragment(meta as unknown as Fragment["meta"], new Uint8Array(0));
  try {
    if (!(fragment.mass > 0)) return null;
    const inertia = principalOf(fragment);
    return {
      mass: fragment.mass,
      com: [...fragment.centerOfMass],
      moments: inertia.moments,
      frame: inertia.frame,
      linearVelocity: vec3(meta["linear_velocity"]),
      angularVelocity: vec3(meta["angular_velocity"]),
      shapes: fragment.shapes,
    };
  } catch {
    return null; // no centre of mass, or malformed shapes: no body
  }
}

function extension(object: THREE.Object3D, name: string): Json | null {
  const all = object.userData["gltfExtensions"] as Record<string, Json> | undefined;
  return all?.[name] ?? null;
}

async function omiShape(gltf: GLTF, index: number, offset: THREE.Vector3): Promise<ConvexShape | null> {
  const json = gltf.parser.json as Json;
  const list = ((json["extensions"] as Json | undefined)?.["OMI_physics_shape"] as Json | undefined)?.["shapes"];
  const shape = Array.isArray(list) ? (list[index] as Json | undefined) : undefined;
  const mesh = (shape?.["convex"] as Json | undefined)?.["mesh"];
  if (shape?.["type"] !== "convex" || typeof mesh !== "number") return null;
  const loaded = (await gltf.parser.getDependency("mesh", mesh)) as THREE.Object3D;
  let found: ConvexShape | null = null;
  loaded.traverse((child) => {
    const geometry = (child as THREE.Mesh).geometry as THREE.BufferGeometry | undefined;
    const position = geometry?.getAttribute("position");
    if (found !== null || position === undefined) return;
    const points = new Float32Array(position.count * 3);
    for (let i = 0; i < position.count; i += 1) {
      points[3 * i] = position.getX(i) + offset.x;
      points[3 * i + 1] = position.getY(i) + offset.y;
      points[3 * i + 2] = position.getZ(i) + offset.z;
    }
    const index = geometry!.getIndex();
    found = { points, indices: index === null ? new Uint32Array(0) : new Uint32Array(index.array) };
  });
  return found;
}

/**
 * The body of a fragment node of a loaded GLB (`node`: its Object3D, placed in the mesh
 * frame by its parents): OMI physics first, else the node's extras.
 */
export async function bodyFromNode(gltf: GLTF, node: THREE.Object3D): Promise<BodySpec | null> {
  const motion = extension(node, "OMI_physics_body")?.["motion"] as Json | undefined;
  if (motion === undefined || !(Number(motion["mass"]) > 0)) return bodyFromMeta(node.userData);
  node.updateMatrix();
  const local = new THREE.Vector3(...vec3(motion["centerOfMass"]));
  const com = local.clone().applyMatrix4(node.matrix);
  const shapes: ConvexShape[] = [];
  for (const child of node.children) {
    const shape = (extension(child, "OMI_physics_body")?.["collider"] as Json | undefined)?.["shape"];
    if (typeof shape !== "number") continue;
    const offset = child.position.clone().sub(local);
    const convex = await omiShape(gltf, shape, offset);
    if (convex !== null) shapes.push(convex);
  }
  return {
    mass: Number(motion["mass"]),
    com: [com.x, com.y, com.z],
    moments: vec3(motion["inertiaDiagonal"], [1, 1, 1]),
    frame: quat(motion["inertiaOrientation"]) ?? [0, 0, 0, 1],
    linearVelocity: vec3(motion["linearVelocity"]),
    angularVelocity: vec3(motion["angularVelocity"]),
    shapes,
  };
}

/** The inertia tensor `R diag(moments) Rᵀ` of a body (mesh axes), row by row. */
export function tensorOf(spec: BodySpec): number[][] {
  const r = new THREE.Matrix4().makeRotationFromQuaternion(new THREE.Quaternion(...spec.frame));
  const e = r.elements; // column-major: R[i][j] = e[4 j + i]
  return [0, 1, 2].map((i) =>
    [0, 1, 2].map((j) => [0, 1, 2].reduce((sum, k) => sum + e[4 * k + i]! * spec.moments[k]! * e[4 * k + j]!, 0)),
  );
}
