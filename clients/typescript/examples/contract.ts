/**
 * The contract scenario (`tests/contract/SCENARIO.md`) run with the TypeScript client.
 *
 * Usage: `node dist/examples/contract.js BASE_URL API_KEY SPOT_OBJ_PATH`
 *
 * Prints the scenario's JSON document (keys sorted) on stdout; exits non-zero with a
 * one-line message on stderr when the client itself failed.
 */

import { pathToFileURL } from "node:url";

import { ApiError, CleaveClient, type FragmentMeta } from "../src/index.js";

const IMPACT = [0.1, 0.2, 0.3] as const;
const UNKNOWN_MESH = "mesh_" + "0".repeat(32);
const UNKNOWN_PATTERN = "pat_" + "0".repeat(32);

type Doc = Record<string, unknown>;

class ScenarioError extends Error {}

async function expectError(name: string, call: () => Promise<unknown>): Promise<Doc> {
  try {
    await call();
  } catch (error) {
    if (error instanceof ApiError) return { case: name, status: error.status, type: error.type };
    throw error;
  }
  throw new ScenarioError(`${name}: the request succeeded but should have failed`);
}

function sameBytes(a: Uint8Array, b: Uint8Array): boolean {
  return a.byteLength === b.byteLength && Buffer.compare(a, b) === 0;
}

export async function run(baseUrl: string, apiKey: string, spot: string): Promise<Doc> {
  const cleave = new CleaveClient(baseUrl, { apiKey });
  const anonymous = new CleaveClient(baseUrl);
  const doc: Doc = {};

  const mesh = await cleave.uploadMesh(spot);
  doc["mesh"] = { id: mesh.id, triangles: mesh.triangles };

  const pattern = await cleave.createPattern("uniform", 24, { seed: 7 });
  doc["pattern"] = { id: pattern.id, cells: pattern.cells };

  const frames: [FragmentMeta, Uint8Array][] = [];
  const stream = await cleave.fracture(mesh.id, pattern.id, IMPACT, { seed: 3 });
  for await (const fragment of stream) frames.push([fragment.meta, fragment.glb]);
  const { header, trailer, resultId } = stream;
  if (trailer === null || resultId === null) throw new ScenarioError("the stream has no TAIL or result");
  doc["fracture"] = {
    result_id: resultId,
    head_cells: header.cells,
    fragments: frames.map(([meta, glb]) => ({
      id: meta.id,
      cell: meta.cell,
      triangles: meta.triangles,
      glb_bytes: glb.byteLength,
    })),
    tail_fragments: trailer.fragments,
  };

  const reads: Doc[] = [];
  for (const [meta, glb] of frames) {
    const info = await cleave.getFragment(meta.id);
    const data = await cleave.downloadFragment(meta.id);
    if (info.id !== meta.id || !sameBytes(data, glb)) {
      throw new ScenarioError(`fragment ${meta.id}: stored bytes differ from the stream`);
    }
    reads.push({ id: meta.id, glb_bytes: data.byteLength });
  }
  doc["fragment_reads"] = reads;
  doc["result_glb_bytes"] = (await cleave.downloadResult(resultId)).byteLength;

  const variantSet = await cleave.buildVariants(mesh.id, "uniform-200", 4, { seed: 0 });
  const swap = await cleave.swap(mesh.id, [0.0, 0.5, 0.0]);
  doc["swap"] = {
    set_id: variantSet.id,
    variant_id: swap.variant_id,
    variant_bytes: (await cleave.downloadVariant(swap.variant_id)).byteLength,
  };

  const drain = async (opened: Promise<AsyncIterable<unknown>>): Promise<void> => {
    for await (const _ of await opened) void _;
  };
  doc["errors"] = [
    await expectError("unknown_mesh", () => cleave.getMesh(UNKNOWN_MESH)),
    await expectError("bad_pattern", () => cleave.createPattern("uniform", 0)),
    await expectError("no_api_key", () =>
      drain(anonymous.fracture(mesh.id, pattern.id, IMPACT, { seed: 3 })),
    ),
    await expectError("unknown_pattern", () =>
      drain(cleave.fracture(mesh.id, UNKNOWN_PATTERN, IMPACT, { seed: 3 })),
    ),
    await expectError("bad_stream_ref", () => cleave.getFragment("not-an-id")),
  ];
  return doc;
}

/** JSON with every object's keys sorted (as Python's `json.dumps(sort_keys=True)`). */
export function sortedJson(value: unknown, indent = 1): string {
  return JSON.stringify(
    value,
    (_key, v: unknown) => {
      if (v === null || typeof v !== "object" || Array.isArray(v)) return v;
      const entries = Object.entries(v as Record<string, unknown>).sort(([a], [b]) =>
        a < b ? -1 : a > b ? 1 : 0,
      );
      return Object.fromEntries(entries);
    },
    indent,
  );
}

async function main(argv: string[]): Promise<number> {
  if (argv.length !== 3) {
    process.stderr.write("usage: contract BASE_URL API_KEY SPOT_OBJ_PATH\n");
    return 2;
  }
  const [baseUrl, apiKey, spot] = argv as [string, string, string];
  try {
    process.stdout.write(sortedJson(await run(baseUrl, apiKey, spot)) + "\n");
    return 0;
  } catch (error) {
    const message = error instanceof Error ? `${error.name}: ${error.message}` : String(error);
    process.stderr.write(`contract: ${message.split("\n")[0]}\n`);
    return 1;
  }
}

if (process.argv[1] !== undefined && import.meta.url === pathToFileURL(process.argv[1]).href) {
  process.exitCode = await main(process.argv.slice(2));
}
