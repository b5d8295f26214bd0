/**
 * Reader of the prepared-mesh artifact (`GET /v1/meshes/{id}/file`, format
 * `service/cleave/prep/FORMAT.md`): the surface the service fractures and its convex
 * decomposition. The checksum is not verified (the bytes come straight from the store);
 * the arrays are little-endian, as on every platform a browser runs on.
 */

/** A texture reference of a source material (`image`: index into the images). */
export interface TextureRef {
  image: number;
  tex_coord: number;
  sampler: [number | null, number | null, number, number];
  transform: number[] | null;
}

/** A source material as the artifact's header describes it (glTF metallic-roughness). */
export interface SourceMaterial {
  name: string;
  base_color?: number[];
  metallic?: number;
  roughness?: number;
  emissive?: number[];
  alpha_mode?: string;
  alpha_cutoff?: number;
  double_sided?: boolean;
  base_color_texture?: TextureRef | null;
  [slot: string]: unknown;
}

/** A texture image: its original file bytes and media type. */
export interface SourceImage {
  data: Uint8Array;
  mimeType: string;
}

const MAGIC = "CLVMESH\n";
/** Versions read: 1, and 2 (adds the source materials and their texture images). */
const FORMAT_VERSIONS = [1, 2];

interface ArrayEntry {
  name: string;
  dtype: string;
  shape: number[];
  offset: number;
}

/** One convex piece of the decomposition (mesh coordinates, outward triangles). */
export interface Hull {
  vertices: Float64Array;
  triangles: Int32Array;
}

export interface PreparedMesh {
  header: Record<string, unknown>;
  positions: Float64Array;
  triangles: Int32Array;
  cornerNormals: Float32Array;
  cornerUvs: Float32Array | null;
  materials: Int32Array;
  /** 1 where preparation added the triangle (a hole's cap). */
  generated: Uint8Array;
  hulls: Hull[];
  /** Per material index, its description (version 2; `null`: unknown). */
  sourceMaterials: (SourceMaterial | null)[];
  images: SourceImage[];
}

type Typed = Float64Array | Float32Array | Int32Array | Uint8Array | BigInt64Array;

function view(buffer: ArrayBuffer, start: number, entry: ArrayEntry, end: number): Typed {
  const count = entry.shape.reduce((a, b) => a * b, 1);
  const at = start + entry.offset;
  const make: Record<string, [number, (b: ArrayBuffer, o: number, n: number) => Typed]> = {
    "<f8": [8, (b, o, n) => new Float64Array(b, o, n)],
    "<f4": [4, (b, o, n) => new Float32Array(b, o, n)],
    "<i4": [4, (b, o, n) => new Int32Array(b, o, n)],
    "<i8": [8, (b, o, n) => new BigInt64Array(b, o, n)],
    "|u1": [1, (b, o, n) => new Uint8Array(b, o, n)],
  };
  const kind = make[entry.dtype];
  if (kind === undefined) throw new Error(`prepared mesh: array ${entry.name} has dtype ${entry.dtype}`);
  if (at + count * kind[0] > end) throw new Error(`prepared mesh: array ${entry.name} runs past the end`);
  return kind[1](buffer, at, count);
}

function offsets(values: Typed): number[] {
  return Array.from(values as BigInt64Array, (v) => Number(v));
}

/** Parse the artifact's bytes. */
export function parsePreparedMesh(buffer: ArrayBuffer): PreparedMesh {
  const bytes = new Uint8Array(buffer);
  if (bytes.byteLength < 48 || new TextDecoder().decode(bytes.subarray(0, 8)) !== MAGIC) {
    throw new Error("not a Cleave prepared-mesh file");
  }
  const fixed = new DataView(buffer, 8, 8);
  const version = fixed.getUint32(0, true);
  const headerLength = fixed.getUint32(4, true);
  if (!FORMAT_VERSIONS.includes(version)) throw new Error(`prepared-mesh format version ${version} is not supported`);
  const header = JSON.parse(new TextDecoder().decode(bytes.subarray(16, 16 + headerLength))) as Record<
    string,
    unknown
  >;
  const start = Math.ceil((16 + headerLength) / 8) * 8;
  const arrays = new Map<string, Typed>();
  for (const entry of header["arrays"] as ArrayEntry[]) {
    arrays.set(entry.name, view(buffer, start, entry, buffer.byteLength - 32));
  }
  const get = <T extends Typed>(name: string): T => {
    const found = arrays.get(name);
    if (found === undefined) throw new Error(`prepared mesh: array ${name} is missing`);
    return found as T;
  };
  const hullVertices = get<Float64Array>("hull_vertices");
  const hullTriangles = get<Int32Array>("hull_triangles");
  const vo = offsets(get("hull_vertex_offsets"));
  const to = offsets(get("hull_triangle_offsets"));
  const hulls: Hull[] = [];
  for (let h = 0; h + 1 < vo.length; h += 1) {
    hulls.push({
      vertices: hullVertices.subarray(vo[h]! * 3, vo[h + 1]! * 3),
      triangles: hullTriangles.subarray(to[h]! * 3, to[h + 1]! * 3),
    });
  }
  const doc = header["materials"] as { materials?: (SourceMaterial | null)[]; images?: { mime_type: string }[] } | null;
  const images: SourceImage[] = [];
  if (doc?.images !== undefined && arrays.has("image_offsets")) {
    const io = offsets(get("image_offsets"));
    const data = get<Uint8Array>("image_data");
    doc.images.forEach((meta, k) => {
      images.push({ data: data.subarray(io[k]!, io[k + 1]!), mimeType: meta.mime_type });
    });
  }
  return {
    header,
    sourceMaterials: doc?.materials ?? [],
    images,
    positions: get("positions"),
    triangles: get("triangles"),
    cornerNormals: get("corner_normals"),
    cornerUvs: header["has_uvs"] === true ? get<Float32Array>("corner_uvs") : null,
    materials: get("materials"),
    generated: get("generated"),
    hulls,
  };
}
