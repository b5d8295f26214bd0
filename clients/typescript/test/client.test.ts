/** The client against a real server (`npm test` starts one: see run.ts). */

import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { before, describe, test } from "node:test";

import {
  ApiError,
  AuthError,
  BadRequestError,
  CleaveClient,
  JobFailedError,
  NotFoundError,
  type Fragment,
  type JobInfo,
  type MeshInfo,
  type PatternInfo,
} from "../src/index.js";
import { assertGlb, client, liveServer, liveSkip, meshPath } from "./helpers.js";

const UNKNOWN_MESH = "mesh_" + "0".repeat(32);
const UNKNOWN_PATTERN = "pat_" + "0".repeat(32);
const IMPACT = [0.1, 0.2, 0.3] as const;
const TETRAHEDRON = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

/** The error `call` throws (fails the test if it succeeds). */
async function failure(call: () => Promise<unknown>): Promise<unknown> {
  try {
    await call();
  } catch (error) {
    return error;
  }
  assert.fail("the call succeeded but should have failed");
}

function assertProblem(error: unknown, status: number, type?: string): asserts error is ApiError {
  assert.ok(error instanceof ApiError, String(error));
  assert.equal(error.status, status);
  assert.equal(error.problem["status"], status);
  assert.match(error.type, /^urn:cleave:problem:[a-z-]+$/);
  if (type !== undefined) assert.equal(error.type, type);
  assert.ok(error.title.length > 0);
  assert.ok(error.detail.length > 0);
  assert.equal(error.headers.get("content-type"), "application/problem+json");
}

describe("against a real server", { skip: liveSkip() }, () => {
  let cleave: CleaveClient;
  let anonymous: CleaveClient;
  let mesh: MeshInfo;
  let pattern: PatternInfo;
  let streamed: Fragment[];
  let resultId: string;

  before(() => {
    cleave = client();
    anonymous = client({ apiKey: "" });
  });

  test("health and readiness", async () => {
    assert.equal((await cleave.health()).status, "ok");
    const ready = await cleave.ready();
    assert.equal(ready.status, "ready");
    assert.ok(ready.workers >= 1);
  });

  test("uploads a mesh and reports the job's progress", async () => {
    const seen: number[] = [];
    const jobs: JobInfo[] = [];
    mesh = await cleave.uploadMesh(meshPath("spot.obj"), {
      name: "spot",
      progress: (fraction, job) => {
        seen.push(fraction);
        jobs.push(job);
      },
    });
    assert.match(mesh.id, /^mesh_[0-9a-f]{32}$/);
    assert.equal(mesh.status, "ready");
    assert.equal(mesh.triangles, 5856);
    assert.ok(seen.length >= 1);
    assert.equal(seen.at(-1), 1);
    assert.deepEqual(
      [...seen].sort((a, b) => a - b),
      seen,
      "progress never goes back",
    );
    // the callback sees each change of progress (the job may still be "running" at 1.0)
    assert.ok(jobs.every((job) => job.id === jobs[0]!.id && job.kind === "prepare-mesh"));
    assert.equal(jobs.at(-1)?.progress, 1);
  });

  test("reads meshes back", async () => {
    assert.equal((await cleave.getMesh(mesh.id)).id, mesh.id);
    assert.ok((await cleave.listMeshes()).some((m) => m.id === mesh.id));
    const file = await cleave.downloadMesh(mesh.id);
    assert.equal(file.byteLength, mesh.bytes);
  });

  test("uploads bytes with an explicit format, then deletes the mesh", async () => {
    const tet = await cleave.uploadMesh(new TextEncoder().encode(TETRAHEDRON), {
      format: "obj",
      name: "tet",
    });
    assert.equal(tet.triangles, 4);
    assert.equal(tet.name, "tet");
    await cleave.deleteMesh(tet.id);
    assertProblem(await failure(() => cleave.getMesh(tet.id)), 404);
  });

  test("an unreadable mesh fails its job with the problem", async () => {
    const job = await cleave.startMeshUpload(new TextEncoder().encode("no triangles here\n"), {
      format: "obj",
    });
    const error = await failure(() => cleave.waitJob(job.id));
    assert.ok(error instanceof JobFailedError, String(error));
    assert.equal(error.job.status, "failed");
    assert.match(String(error.problem["type"]), /^urn:cleave:problem:/);
  });

  test("patterns: generate, list, read, download, upload, cells", async () => {
    pattern = await cleave.createPattern("uniform", 24, { seed: 7 });
    assert.match(pattern.id, /^pat_[0-9a-f]{32}$/);
    assert.equal(pattern.cells, 24);
    assert.equal(pattern.kind, "uniform");
    const again = await cleave.createPattern({ kind: "uniform", cells: 24, seed: 7 });
    assert.equal(again.id, pattern.id, "the same parameters give the same pattern");

    const all = await cleave.listPatterns();
    assert.ok(all.some((p) => p.id === pattern.id));
    const builtin = all.find((p) => p.name === "uniform-200");
    assert.ok(builtin, "the built-in uniform-200 is seeded");
    assert.equal((await cleave.getPattern(pattern.id)).cells, 24);

    const file = await cleave.downloadPattern(pattern.id);
    assert.equal(file.byteLength, pattern.bytes);
    assert.equal((await cleave.uploadPattern(file)).id, pattern.id);
    const cells = await cleave.patternCells(pattern.id);
    assert.equal(cells.id, pattern.id);
    assert.equal(cells.cells.length, 24);
  });

  test("fracture streams HEAD, a FRAG per fragment and TAIL", async () => {
    const stream = await cleave.fracture(mesh.id, pattern.id, IMPACT, { seed: 3 });
    assert.equal(stream.header.schema, "cleave.fragments");
    assert.equal(stream.header.version, 1);
    assert.equal(stream.header.mesh, mesh.id);
    assert.equal(stream.header.pattern, pattern.id);
    assert.equal(stream.header.cells, 24);
    assert.match(stream.resultId ?? "", /^res_[0-9a-f]+$/);
    streamed = [];
    for await (const fragment of stream) {
      assertGlb(fragment.glb);
      assert.match(fragment.id, /^frg_[0-9a-f]+$/);
      assert.equal(fragment.parentId, mesh.id);
      assert.ok(fragment.volume > 0);
      streamed.push(fragment);
    }
    assert.equal(stream.trailer?.status, "ok");
    assert.equal(stream.trailer?.fragments, streamed.length);
    assert.ok(streamed.length > 1);
    resultId = stream.resultId!;
  });

  test("the same fracture again gives the same result and fragments", async () => {
    const stream = await cleave.fracture(mesh.id, pattern.id, IMPACT, { seed: 3 });
    const again = await stream.toArray();
    assert.equal(stream.resultId, resultId);
    assert.deepEqual(
      again.map((f) => [f.id, f.glb.byteLength]),
      streamed.map((f) => [f.id, f.glb.byteLength]),
    );
  });

  test("stored fragments and the result equal what was streamed", async () => {
    for (const fragment of streamed) {
      const meta = await cleave.getFragment(fragment.id);
      assert.equal(meta.id, fragment.id);
      assert.equal(meta.triangles, fragment.meta.triangles);
      const glb = await cleave.downloadFragment(fragment.id);
      assert.deepEqual(glb, fragment.glb);
    }
    const result = await cleave.getResult(resultId);
    assert.deepEqual(
      result.fragments,
      streamed.map((f) => f.id),
    );
    assertGlb(await cleave.downloadResult(resultId));
  });

  test("fracture as one GLB", async () => {
    assertGlb(await cleave.fractureGlb(mesh.id, pattern.id, IMPACT, { seed: 3 }));
  });

  test("a fragment fractures again", async () => {
    const target = streamed.reduce((a, b) => (a.volume >= b.volume ? a : b));
    const [x, y, z] = target.meta.center_of_mass as [number, number, number];
    const stream = await cleave.fractureFragment(target.id, "uniform-64", [x, y, z], { seed: 1 });
    const pieces = await stream.toArray();
    assert.ok(pieces.length >= 1);
    assert.equal(stream.trailer?.fragments, pieces.length);
    for (const piece of pieces) {
      assert.equal(piece.parentId, target.id);
      assertGlb(piece.glb);
    }
  });

  test("leaving a stream early releases it; the server goes on", async () => {
    const stream = await cleave.fracture(mesh.id, "uniform-200", [0, 0.4, 0], { seed: 9 });
    for await (const fragment of stream) {
      assertGlb(fragment.glb);
      break;
    }
    assert.equal(stream.fragmentCount, 1);
    assert.equal((await cleave.health()).status, "ok");
  });

  test("variants: build a set, swap, download", async () => {
    const fractions: number[] = [];
    const set = await cleave.buildVariants(mesh.id, "uniform-200", 4, {
      seed: 0,
      progress: (f) => fractions.push(f),
    });
    assert.match(set.id, /^vset_[0-9a-f]{32}$/);
    assert.equal(set.count, 4);
    assert.equal(set.variants.length, 4);
    assert.equal(fractions.at(-1), 1);
    const listed = await cleave.listVariants(mesh.id);
    assert.equal(listed.current, set.id);

    const swap = await cleave.swap(mesh.id, [0.0, 0.5, 0.0]);
    assert.equal(swap.set_id, set.id);
    assert.ok(set.variants.some((v) => v.id === swap.variant_id));
    assert.equal(swap.transform.length, 4);
    const glb = await cleave.downloadVariant(swap.variant_id);
    assertGlb(glb);
    const entry = set.variants.find((v) => v.id === swap.variant_id);
    assert.equal(glb.byteLength, entry?.bytes);
    const pinned = await cleave.swap(mesh.id, [0.0, 0.5, 0.0], { setId: set.id, direction: [0, -1, 0] });
    assert.equal(pinned.set_id, set.id);
  });

  test("404: unknown mesh, pattern, result", async () => {
    const mesh404 = await failure(() => cleave.getMesh(UNKNOWN_MESH));
    assertProblem(mesh404, 404, "urn:cleave:problem:not-found");
    assert.ok(mesh404 instanceof NotFoundError);
    const fracture404 = await failure(() => cleave.fracture(mesh.id, UNKNOWN_PATTERN, IMPACT, { seed: 3 }));
    assertProblem(fracture404, 404, "urn:cleave:problem:not-found");
    assertProblem(await failure(() => cleave.downloadResult("res_" + "0".repeat(32))), 404);
  });

  test("422: invalid pattern parameters and malformed IDs", async () => {
    const bad = await failure(() => cleave.createPattern("uniform", 0));
    assertProblem(bad, 422, "urn:cleave:problem:validation-error");
    assert.ok(bad instanceof BadRequestError);
    assertProblem(
      await failure(() => cleave.getFragment("not-an-id")),
      422,
      "urn:cleave:problem:validation-error",
    );
  });

  test("401: writes without the API key", async () => {
    const denied = await failure(() => anonymous.fracture(mesh.id, pattern.id, IMPACT, { seed: 3 }));
    assertProblem(denied, 401);
    assert.ok(denied instanceof AuthError);
    assertProblem(await failure(() => anonymous.uploadMesh(meshPath("spot.obj"))), 401);
    const wrong = new CleaveClient(liveServer()!.url, { apiKey: "not-the-key" });
    assertProblem(await failure(() => wrong.createPattern("uniform", 8)), 401);
    assert.equal((await anonymous.getMesh(mesh.id)).id, mesh.id, "reads need no key");
  });

  test("the mesh file can be given as bytes too", async () => {
    const bytes = new Uint8Array(readFileSync(meshPath("spot.obj")));
    const job = await cleave.startMeshUpload(bytes, { format: "obj" });
    const done = await cleave.waitJob(job.id, { pollMs: 20 });
    assert.equal(done.result?.["mesh_id"], mesh.id, "the same file gives the same mesh");
  });
});
