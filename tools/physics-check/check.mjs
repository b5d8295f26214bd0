// Load a GLB's rigid bodies into the Rapier physics engine and simulate them.
//
// Usage: node [--liftoff-only] check.mjs FILE.glb [--gravity G] [--seconds S] [--hz N]
//          [--floor Y] [--length-unit L] [--inset F] [--iterations N] [--scale K]
//
// Every scene node with an OMI_physics_body `motion` of type dynamic becomes a Rapier
// dynamic body (continuous collision detection on: small fast fragments would tunnel
// through the floor at 60 Hz) at the node's world pose, with the file's mass, centre of mass, principal
// inertia and its orientation (setAdditionalMassProperties) and initial velocities;
// every node below it (before the next body) with an OMI_physics_body `collider` adds
// its OMI_physics_shape `convex` shape: the shape mesh as given (Rapier's convexMesh;
// its own hull of the points if Rapier refuses the mesh, counted as `rehulled`), with
// density 0, so the body's mass properties are exactly the file's. `--inset F` scales
// each shape by 1 - F about its centroid (Rapier makes bogus deep contacts between
// convex shapes that touch exactly, face on face). `--floor Y` adds a fixed cuboid whose
// top face is at height Y; gravity pulls along -Y (glTF's up is +Y); `--length-unit` is
// Rapier's typical object size (its tolerances scale with it); `--iterations` its solver
// iterations. Steps at `--hz` for `--seconds` and prints one JSON object: counts, the
// largest displacement of any body's origin, the lowest collider point over the run and
// at the end, the speeds at the end, how many bodies sleep. Exit 0, or 2 with a message
// on bad input. `--scale K` loads the file scaled by K (positions, shapes, velocities;
// mass by K^3, inertia by K^5; the floor height and length unit are given in the
// file's units, the gravity in the scaled world's) and reports lengths in the file's
// units: Rapier's collision tolerances are absolute (about a millimetre), so its contacts
// between convex shapes of a few centimetres are wrong (deep bogus penetrations between
// shapes a gap apart); objects should be about a metre. (`--liftoff-only` spares V8
// optimising Rapier's WebAssembly: same results, seconds less CPU for short runs.)
import { readFile } from "node:fs/promises";
import RAPIER from "@dimforge/rapier3d-compat";

const GLB_MAGIC = 0x46546c67;
const CHUNK_JSON = 0x4e4f534a;
const CHUNK_BIN = 0x004e4942;
const COMPONENTS = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4 };
const ARRAYS = { 5121: Uint8Array, 5123: Uint16Array, 5125: Uint32Array, 5126: Float32Array };

function fail(message) {
  process.stderr.write(`physics-check: ${message}\n`);
  process.exit(2);
}

function parseArgs(argv) {
  const opts = { gravity: 0, seconds: 2, hz: 60, floor: null, lengthUnit: 1, inset: 0, iterations: 4, scale: 1 };
  const names = {
    "--gravity": "gravity",
    "--seconds": "seconds",
    "--hz": "hz",
    "--floor": "floor",
    "--length-unit": "lengthUnit",
    "--inset": "inset",
    "--iterations": "iterations",
    "--scale": "scale",
  };
  let file = null;
  for (let i = 0; i < argv.length; i++) {
    const arg = argv[i];
    if (arg in names) {
      const value = Number(argv[++i]);
      if (!Number.isFinite(value)) fail(`${arg} needs a number`);
      opts[names[arg]] = value;
    } else if (file === null && !arg.startsWith("--")) {
      file = arg;
    } else {
      fail(`unexpected argument ${arg}`);
    }
  }
  if (file === null) fail("usage: node check.mjs FILE.glb [options]");
  if (!(opts.hz > 0 && opts.seconds >= 0 && opts.lengthUnit > 0 && opts.inset >= 0 && opts.inset < 1 && opts.iterations >= 1 && opts.scale > 0)) {
    fail("bad --hz, --seconds, --length-unit, --inset or --scale");
  }
  return { file, opts };
}

/** The JSON document and binary chunk of a GLB. */
function parseGlb(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (bytes.byteLength < 20 || view.getUint32(0, true) !== GLB_MAGIC || view.getUint32(4, true) !== 2) {
    fail("not a glTF 2.0 binary");
  }
  let json = null;
  let bin = null;
  for (let at = 12; at + 8 <= bytes.byteLength; ) {
    const length = view.getUint32(at, true);
    const kind = view.getUint32(at + 4, true);
    const body = bytes.subarray(at + 8, at + 8 + length);
    if (kind === CHUNK_JSON) json = JSON.parse(new TextDecoder().decode(body));
    else if (kind === CHUNK_BIN && bin === null) bin = body;
    at += 8 + length + (-length & 3);
  }
  if (json === null) fail("no JSON chunk");
  return { doc: json, bin };
}

/** The elements of one accessor as a flat typed array (a copy). */
function readAccessor(glb, index) {
  const acc = glb.doc.accessors?.[index];
  if (!acc) fail(`no accessor ${index}`);
  const Kind = ARRAYS[acc.componentType];
  const width = COMPONENTS[acc.type];
  if (!Kind || !width || acc.sparse) fail(`unsupported accessor ${index}`);
  const bv = glb.doc.bufferViews[acc.bufferView];
  if (bv.buffer !== 0 || glb.bin === null) fail("only the GLB's own buffer is supported");
  const size = Kind.BYTES_PER_ELEMENT;
  const stride = bv.byteStride ?? width * size;
  const start = (bv.byteOffset ?? 0) + (acc.byteOffset ?? 0);
  const data = new DataView(glb.bin.buffer, glb.bin.byteOffset + start);
  const out = new Kind(acc.count * width);
  const get = { 1: "getUint8", 2: "getUint16", 4: Kind === Float32Array ? "getFloat32" : "getUint32" }[size];
  for (let e = 0; e < acc.count; e++) {
    for (let c = 0; c < width; c++) out[e * width + c] = data[get](e * stride + c * size, true);
  }
  return out;
}

/** A triangle mesh's positions (flat xyz) and triangle indices, all primitives together. */
function meshTriangles(glb, meshIndex) {
  const mesh = glb.doc.meshes?.[meshIndex];
  if (!mesh) fail(`no mesh ${meshIndex}`);
  const positions = [];
  const indices = [];
  for (const p of mesh.primitives) {
    if ((p.mode ?? 4) !== 4) fail(`mesh ${meshIndex} has a primitive that is not triangles`);
    const base = positions.length / 3;
    const pos = readAccessor(glb, p.attributes.POSITION);
    const idx = p.indices === undefined ? pos.map((_, i) => i).filter((i) => i < pos.length / 3) : readAccessor(glb, p.indices);
    positions.push(...pos);
    for (const i of idx) indices.push(base + i);
  }
  return { points: new Float32Array(positions), indices: new Uint32Array(indices) };
}

// Rigid transforms {t: [x, y, z], q: [x, y, z, w]}.
const IDENTITY = { t: [0, 0, 0], q: [0, 0, 0, 1] };

function qmul(a, b) {
  return [
    a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
    a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
    a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
    a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2],
  ];
}

function rotate(q, v) {
  const p = qmul(qmul(q, [v[0], v[1], v[2], 0]), [-q[0], -q[1], -q[2], q[3]]);
  return [p[0], p[1], p[2]];
}

function compose(a, b) {
  const r = rotate(a.q, b.t);
  return { t: [a.t[0] + r[0], a.t[1] + r[1], a.t[2] + r[2]], q: qmul(a.q, b.q) };
}

function localTransform(node) {
  if (node.matrix) fail(`node ${node.name ?? ""} uses a matrix (unsupported)`);
  const s = node.scale ?? [1, 1, 1];
  if (s.some((x) => Math.abs(x - 1) > 1e-6)) fail(`node ${node.name ?? ""} is scaled (unsupported)`);
  return { t: node.translation ?? [0, 0, 0], q: node.rotation ?? [0, 0, 0, 1] };
}

/** The collision mesh ({points, indices}, in the collider node's frame) of a collider node, or null. */
function colliderShape(glb, node) {
  const shapeIndex = node.extensions?.OMI_physics_body?.collider?.shape ?? -1;
  if (shapeIndex < 0) return null;
  const shape = glb.doc.extensions?.OMI_physics_shape?.shapes?.[shapeIndex];
  if (!shape) fail(`no OMI shape ${shapeIndex}`);
  if (shape.type !== "convex") fail(`OMI shape type ${shape.type} is not supported here`);
  return meshTriangles(glb, shape.convex.mesh);
}

/** Bodies: {name, pose (world), motion, colliders: [{pose (relative to the body), points}]}. */
function collectBodies(glb) {
  const nodes = glb.doc.nodes ?? [];
  const scene = glb.doc.scenes?.[glb.doc.scene ?? 0];
  const bodies = [];
  const walk = (index, world, body, inBody) => {
    const node = nodes[index];
    const local = localTransform(node);
    const pose = compose(world, local);
    let relative = compose(inBody, local);
    const motion = node.extensions?.OMI_physics_body?.motion;
    if (motion?.type === "dynamic") {
      body = { name: node.name ?? `node${index}`, pose, motion, colliders: [] };
      bodies.push(body);
      relative = IDENTITY;
    }
    const shape = colliderShape(glb, node);
    if (shape !== null && body !== null) body.colliders.push({ pose: relative, ...shape });
    for (const child of node.children ?? []) walk(child, pose, body, relative);
  };
  for (const root of scene?.nodes ?? []) walk(root, IDENTITY, null, IDENTITY);
  return bodies;
}

const vec = (v) => ({ x: v[0], y: v[1], z: v[2] });
const quat = (q) => ({ x: q[0], y: q[1], z: q[2], w: q[3] });

/** The points scaled by 1 - inset about their centroid (a shape inset into itself). */
function inset(points, fraction) {
  if (fraction === 0) return points;
  const n = points.length / 3;
  const mid = [0, 1, 2].map((k) => points.filter((_, i) => i % 3 === k).reduce((a, b) => a + b, 0) / n);
  return points.map((x, i) => mid[i % 3] + (x - mid[i % 3]) * (1 - fraction));
}

/** A convex collider: the mesh as given (Rapier's convexMesh), else Rapier's own hull of its points. */
function convexCollider(points, indices, counts) {
  let cd = RAPIER.ColliderDesc.convexMesh(points, indices);
  if (cd === null) {
    counts.rehulled++;
    cd = RAPIER.ColliderDesc.convexHull(points);
  }
  return cd;
}

function createBody(world, body, counts, fraction) {
  const m = body.motion;
  const lin = rotate(body.pose.q, m.linearVelocity ?? [0, 0, 0]);
  const ang = rotate(body.pose.q, m.angularVelocity ?? [0, 0, 0]);
  let desc = RAPIER.RigidBodyDesc.dynamic()
    .setCcdEnabled(true)
    .setTranslation(...body.pose.t)
    .setRotation(quat(body.pose.q))
    .setLinvel(...lin)
    .setAngvel(vec(ang));
  const given = m.mass !== undefined && m.inertiaDiagonal !== undefined;
  if (given) {
    desc = desc.setAdditionalMassProperties(
      m.mass,
      vec(m.centerOfMass ?? [0, 0, 0]),
      vec(m.inertiaDiagonal),
      quat(m.inertiaOrientation ?? [0, 0, 0, 1]),
    );
  }
  const rb = world.createRigidBody(desc);
  const local = [];
  for (const c of body.colliders) {
    const points = inset(c.points, fraction);
    const cd = convexCollider(points, c.indices, counts);
    if (cd === null) fail(`${body.name}: Rapier cannot build a convex shape`);
    cd.setTranslation(...c.pose.t).setRotation(quat(c.pose.q)).setDensity(given ? 0 : 1);
    world.createCollider(cd, rb);
    for (let i = 0; i < points.length; i += 3) {
      local.push(rotate(c.pose.q, [points[i], points[i + 1], points[i + 2]]).map((x, k) => x + c.pose.t[k]));
    }
  }
  const principal = given ? m.inertiaDiagonal : [0, 0, 0];
  const frame = given ? m.inertiaOrientation ?? [0, 0, 0, 1] : [0, 0, 0, 1];
  return { rb, local, start: body.pose.t, principal, frame };
}

/** The bodies scaled by k (lengths k, mass k^3, inertia k^5), in place. */
function scaleBodies(bodies, k) {
  if (k === 1) return bodies;
  const times = (v, f) => (v === undefined ? v : v.map((x) => x * f));
  for (const b of bodies) {
    b.pose = { t: times(b.pose.t, k), q: b.pose.q };
    const m = { ...b.motion };
    if (m.mass !== undefined) m.mass *= k ** 3;
    m.inertiaDiagonal = times(m.inertiaDiagonal, k ** 5);
    m.centerOfMass = times(m.centerOfMass, k);
    m.linearVelocity = times(m.linearVelocity, k);
    b.motion = m;
    for (const c of b.colliders) {
      c.pose = { t: times(c.pose.t, k), q: c.pose.q };
      c.points = c.points.map((x) => x * k);
    }
  }
  return bodies;
}

/** The lowest world height of a body's collision points at its current pose. */
function lowest(sim) {
  const t = sim.rb.translation();
  const { x, y, z, w } = sim.rb.rotation();
  // the second row of the rotation matrix
  const r0 = 2 * (x * y + w * z);
  const r1 = 1 - 2 * (x * x + z * z);
  const r2 = 2 * (y * z - w * x);
  let low = Infinity;
  for (const p of sim.local) low = Math.min(low, r0 * p[0] + r1 * p[1] + r2 * p[2]);
  return t.y + low;
}

function extent(sims) {
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (const s of sims) {
    for (const p of s.local) {
      for (let k = 0; k < 3; k++) {
        lo[k] = Math.min(lo[k], s.start[k] + p[k]);
        hi[k] = Math.max(hi[k], s.start[k] + p[k]);
      }
    }
  }
  return { lo, hi };
}

const norm = (v) => Math.hypot(v.x, v.y, v.z);

/** Kinetic energy of the bodies (translation and rotation), in the world's units. */
function kineticEnergy(sims) {
  let e = 0;
  for (const s of sims) {
    const v = s.rb.linvel();
    const w = s.rb.angvel();
    e += 0.5 * s.rb.mass() * (v.x * v.x + v.y * v.y + v.z * v.z);
    // rotational: 1/2 w . I w with the principal inertia in the body frame
    const q = s.rb.rotation();
    const inv = [-q.x, -q.y, -q.z, q.w];
    const local = rotate(inv, [w.x, w.y, w.z]);
    const f = s.frame;
    const p = rotate([-f[0], -f[1], -f[2], f[3]], local);
    const d = s.principal;
    e += 0.5 * (d[0] * p[0] * p[0] + d[1] * p[1] * p[1] + d[2] * p[2] * p[2]);
  }
  return e;
}

async function main() {
  const { file, opts } = parseArgs(process.argv.slice(2));
  const glb = parseGlb(new Uint8Array(await readFile(file)));
  await RAPIER.init();
  const world = new RAPIER.World(vec([0, -opts.gravity, 0]));
  world.timestep = 1 / opts.hz;
  const k = opts.scale;
  world.lengthUnit = opts.lengthUnit * k;
  world.numSolverIterations = opts.iterations;
  const bodies = scaleBodies(collectBodies(glb), k);
  const counts = { rehulled: 0 };
  const sims = bodies.map((b) => createBody(world, b, counts, opts.inset));
  const box = extent(sims);
  if (opts.floor !== null) {
    const size = Math.max(...box.hi.map((h, i) => h - box.lo[i]), opts.lengthUnit * k);
    const half = 100 * size;
    const centre = [(box.lo[0] + box.hi[0]) / 2, opts.floor * k - half, (box.lo[2] + box.hi[2]) / 2];
    world.createCollider(RAPIER.ColliderDesc.cuboid(half, half, half).setTranslation(...centre));
  }
  const steps = Math.round(opts.seconds * opts.hz);
  let maxDisplacement = 0;
  let worst = null;
  let minHeight = Math.min(...sims.map(lowest));
  const initialMinHeight = minHeight;
  let minStep = 0;
  let lowestBody = null;
  let asleepAt = null;
  for (let step = 0; step < steps; step++) {
    world.step();
    const asleep = sims.every((s) => s.rb.isSleeping());
    if (asleep && asleepAt === null) asleepAt = (step + 1) / opts.hz;
    if (!asleep) asleepAt = null;
    sims.forEach((s, i) => {
      const t = s.rb.translation();
      const d = Math.hypot(t.x - s.start[0], t.y - s.start[1], t.z - s.start[2]);
      if (d > maxDisplacement) {
        maxDisplacement = d;
        worst = bodies[i].name;
      }
      const low = lowest(s);
      if (low < minHeight) {
        minHeight = low;
        minStep = step + 1;
        lowestBody = bodies[i].name;
      }
    });
  }
  // lengths, speeds and masses back in the file's units
  const report = {
    inset: opts.inset,
    iterations: opts.iterations,
    scale: k,
    bodies: bodies.length,
    colliders: bodies.reduce((n, b) => n + b.colliders.length, 0),
    rehulled: counts.rehulled,
    steps,
    seconds: steps / opts.hz,
    bounds: { lo: box.lo.map((x) => x / k), hi: box.hi.map((x) => x / k) },
    max_displacement: maxDisplacement / k,
    max_displacement_body: worst,
    initial_min_height: initialMinHeight / k,
    min_height: minHeight / k,
    min_height_step: minStep,
    min_height_body: lowestBody,
    final_min_height: Math.min(...sims.map(lowest)) / k,
    final_min_centre_height: Math.min(...sims.map((s) => s.rb.translation().y)) / k,
    final_max_linear_speed: Math.max(0, ...sims.map((s) => norm(s.rb.linvel()))) / k,
    final_max_angular_speed: Math.max(0, ...sims.map((s) => norm(s.rb.angvel()))),
    // the bodies' kinetic energy at the end over their total weight times the mesh size
    // (dimensionless: 1 would be the pile dropped from its own height)
    final_energy_ratio:
      opts.gravity > 0
        ? kineticEnergy(sims) /
          (sims.reduce((w, s) => w + s.rb.mass(), 0) * opts.gravity * Math.max(...box.hi.map((h, i) => h - box.lo[i])))
        : 0,
    sleeping: sims.filter((s) => s.rb.isSleeping()).length,
    all_asleep_since: asleepAt,
    mass: sims.reduce((m, s) => m + s.rb.mass(), 0) / k ** 3,
  };
  process.stdout.write(JSON.stringify(report) + "\n");
}

await main();
