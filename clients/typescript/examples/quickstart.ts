/**
 * The README's tour as a program: upload a mesh, fracture it (streamed), download the
 * result and a fragment, build swap variants and swap.
 *
 * Usage: `node dist/examples/quickstart.js [BASE_URL [API_KEY [MESH_PATH]]]`
 */

import { ApiError, CleaveClient, type Fragment } from "../src/index.js";

const [baseUrl = "http://127.0.0.1:8000", apiKey = process.env["CLEAVE_API_KEY"], meshPath = "spot.obj"] =
  process.argv.slice(2);

const cleave = new CleaveClient(baseUrl, apiKey === undefined ? {} : { apiKey });

// Upload a mesh (a path, or bytes with `format`) and wait for its preparation job.
const mesh = await cleave.uploadMesh(meshPath, {
  progress: (fraction) => console.log(`prepared ${Math.round(fraction * 100)}%`),
});
console.log("mesh", mesh.id, mesh.triangles, "triangles");

// A pattern: a built-in by name ("uniform-200", "glass", …) or a generated one.
const pattern = await cleave.createPattern("uniform", 24, { seed: 7 });

// Fracture: resolves once the HEAD frame is in; fragments arrive one by one.
const stream = await cleave.fracture(mesh.id, pattern.id, [0.1, 0.2, 0.3], { seed: 3 });
console.log("result", stream.resultId, "of", stream.header.cells, "cells");
const fragments: Fragment[] = [];
for await (const fragment of stream) {
  console.log(" ", fragment.id, fragment.cell, fragment.volume.toFixed(5), fragment.glb.byteLength, "bytes");
  fragments.push(fragment);
}
console.log("trailer", stream.trailer);

// A fragment's rigid body, typed for a physics engine (e.g. Rapier): its compound shape
// is any number of convex pieces, points relative to the centre of mass.
const body = fragments[0]!;
console.log("body", body.mass, body.centerOfMass, body.inertiaDiagonal, body.inertiaOrientation);
for (const { points, indices } of body.shapes) console.log("  shape", points.length / 3, indices.length / 3);

// The stored result and its fragments.
const glb = await cleave.downloadResult(stream.resultId!);
const first = await cleave.downloadFragment(fragments[0]!.id);
console.log("result GLB", glb.byteLength, "bytes; first fragment", first.byteLength, "bytes");

// Or the whole fracture as one GLB.
const whole = await cleave.fractureGlb(mesh.id, "uniform-200", [0, 0.1, 0]);
console.log("one GLB", whole.byteLength, "bytes");

// Swap variants: build a set once, then look up the nearest variant per impact.
const set = await cleave.buildVariants(mesh.id, "uniform-200", 4);
const swap = await cleave.swap(mesh.id, [0, 0.5, 0]);
const variant = await cleave.downloadVariant(swap.variant_id);
console.log("set", set.id, "swap", swap.variant_id, variant.byteLength, "bytes");

// Errors carry the problem details.
try {
  await cleave.getMesh("mesh_00000000000000000000000000000000");
} catch (error) {
  if (!(error instanceof ApiError)) throw error;
  console.log("error", error.status, error.type, error.detail);
}
