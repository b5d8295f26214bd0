/**
 * The prepared mesh drawn whole, before any fracture: its surface with the source
 * materials (base colour, metal/roughness, emissive and the base-colour texture, from a
 * version-2 artifact), grey where none is known, and the caps preparation added tinted.
 */

import type { PreparedMesh, SourceImage, SourceMaterial } from "./cmesh.js";
import { THREE } from "./vendor.js";

const GREY = new THREE.Color(0.8, 0.8, 0.8);
const CAP = new THREE.Color(0.85, 0.45, 0.3);
const WRAP: Record<number, THREE.Wrapping> = {
  10497: THREE.RepeatWrapping,
  33071: THREE.ClampToEdgeWrapping,
  33648: THREE.MirroredRepeatWrapping,
};

async function texture(image: SourceImage, wrapS: number, wrapT: number): Promise<THREE.Texture> {
  const url = URL.createObjectURL(new Blob([image.data.slice()], { type: image.mimeType }));
  try {
    const element = new Image();
    element.src = url;
    await element.decode();
    // The artifact keeps the source's UVs (v up): the image is flipped on upload.
    const tex = new THREE.Texture(element);
    tex.colorSpace = THREE.SRGBColorSpace;
    tex.wrapS = WRAP[wrapS] ?? THREE.RepeatWrapping;
    tex.wrapT = WRAP[wrapT] ?? THREE.RepeatWrapping;
    tex.needsUpdate = true;
    return tex;
  } finally {
    URL.revokeObjectURL(url);
  }
}

async function material(source: SourceMaterial | null, images: SourceImage[], hasUvs: boolean): Promise<THREE.Material> {
  if (source === null) return new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.9, metalness: 0 });
  const [r, g, b, a] = source.base_color ?? [1, 1, 1, 1];
  const out = new THREE.MeshStandardMaterial({
    name: source.name,
    color: new THREE.Color(r, g, b),
    opacity: a ?? 1,
    transparent: source.alpha_mode === "BLEND",
    alphaTest: source.alpha_mode === "MASK" ? (source.alpha_cutoff ?? 0.5) : 0,
    metalness: source.metallic ?? 1,
    roughness: source.roughness ?? 1,
    emissive: new THREE.Color(...((source.emissive ?? [0, 0, 0]) as [number, number, number])),
    side: source.double_sided === true ? THREE.DoubleSide : THREE.FrontSide,
    vertexColors: true,
  });
  const ref = source.base_color_texture;
  const image = ref === undefined || ref === null ? undefined : images[ref.image];
  if (ref && image !== undefined && hasUvs) out.map = await texture(image, ref.sampler[2], ref.sampler[3]);
  return out;
}

/** The surface as one mesh with a geometry group (and material) per source material. */
export async function surfaceMesh(prepared: PreparedMesh): Promise<THREE.Mesh> {
  const { positions, triangles, cornerNormals, cornerUvs, materials, generated } = prepared;
  const count = triangles.length / 3;
  const order = Array.from({ length: count }, (_, t) => t).sort((a, b) => materials[a]! - materials[b]! || a - b);
  const pos = new Float32Array(count * 9);
  const nor = new Float32Array(count * 9);
  const col = new Float32Array(count * 9);
  const uv = cornerUvs === null ? null : new Float32Array(count * 6);
  const geometry = new THREE.BufferGeometry();
  let groupStart = 0;
  order.forEach((t, slot) => {
    const shade = generated[t] === 1 ? CAP : prepared.sourceMaterials[materials[t]!] ? WHITE : GREY;
    for (let c = 0; c < 3; c += 1) {
      const v = triangles[3 * t + c]!;
      const at = 9 * slot + 3 * c;
      for (let k = 0; k < 3; k += 1) {
        pos[at + k] = positions[3 * v + k]!;
        nor[at + k] = cornerNormals[9 * t + 3 * c + k]!;
      }
      col.set([shade.r, shade.g, shade.b], at);
      if (uv !== null) uv.set([cornerUvs![6 * t + 2 * c]!, cornerUvs![6 * t + 2 * c + 1]!], 6 * slot + 2 * c);
    }
    const next = order[slot + 1];
    if (next === undefined || materials[next] !== materials[t]) {
      geometry.addGroup(groupStart * 3, (slot + 1 - groupStart) * 3, materials[t]!);
      groupStart = slot + 1;
    }
  });
  geometry.setAttribute("position", new THREE.BufferAttribute(pos, 3));
  geometry.setAttribute("normal", new THREE.BufferAttribute(nor, 3));
  geometry.setAttribute("color", new THREE.BufferAttribute(col, 3));
  if (uv !== null) geometry.setAttribute("uv", new THREE.BufferAttribute(uv, 2));
  const top = Math.max(0, ...Array.from(new Set(materials)));
  const list: THREE.Material[] = [];
  for (let m = 0; m <= top; m += 1) {
    list.push(await material(prepared.sourceMaterials[m] ?? null, prepared.images, uv !== null));
  }
  const mesh = new THREE.Mesh(geometry, list);
  mesh.name = "mesh";
  return mesh;
}

const WHITE = new THREE.Color(1, 1, 1);
