/**
 * The contract program (`examples/contract.ts`, the scenario of tests/contract/SCENARIO.md)
 * against the real server: its document is complete and agrees with the Python program's.
 * (`tests/contract/test_contract.py` runs the same comparison from the Python side.)
 */

import assert from "node:assert/strict";
import { execFile } from "node:child_process";
import { existsSync } from "node:fs";
import { join } from "node:path";
import { describe, test } from "node:test";
import { promisify } from "node:util";

import { liveServer, liveSkip, meshPath } from "./helpers.js";
import { PACKAGE_DIR, REPO_ROOT, venvPython } from "./server.js";

const run = promisify(execFile);
const PROGRAM = join(PACKAGE_DIR, "dist/examples/contract.js");
const PYTHON = venvPython();

type Doc = {
  pattern: { cells: number };
  fracture: {
    head_cells: number;
    tail_fragments: number;
    fragments: { id: string; glb_bytes: number }[];
  };
  fragment_reads: { id: string; glb_bytes: number }[];
  result_glb_bytes: number;
  swap: { variant_bytes: number };
  errors: { case: string; status: number; type: string }[];
};

async function scenario(command: string, args: string[]): Promise<Doc> {
  const live = liveServer()!;
  const { stdout } = await run(command, [...args, live.url, live.apiKey, meshPath("spot.obj")], {
    cwd: REPO_ROOT,
    timeout: 600_000,
    maxBuffer: 16 * 1024 * 1024,
  });
  return JSON.parse(stdout) as Doc;
}

describe("contract scenario", { skip: liveSkip() }, () => {
  let doc: Doc;

  test("the TypeScript program prints a complete document", async () => {
    doc = await scenario(process.execPath, [PROGRAM]);
    const frac = doc.fracture;
    assert.equal(frac.head_cells, 24);
    assert.equal(doc.pattern.cells, 24);
    assert.ok(frac.fragments.length > 1);
    assert.equal(frac.tail_fragments, frac.fragments.length);
    assert.deepEqual(
      doc.fragment_reads,
      frac.fragments.map((f) => ({ id: f.id, glb_bytes: f.glb_bytes })),
    );
    assert.ok(doc.result_glb_bytes > frac.fragments.reduce((n, f) => n + f.glb_bytes, 0) / 2);
    assert.ok(doc.swap.variant_bytes > 0);
    assert.deepEqual(
      doc.errors.map((e) => [e.case, e.status]),
      [
        ["unknown_mesh", 404],
        ["bad_pattern", 422],
        ["no_api_key", 401],
        ["unknown_pattern", 404],
        ["bad_stream_ref", 422],
      ],
    );
    assert.ok(doc.errors.every((e) => e.type.startsWith("urn:cleave:problem:")));
  });

  test(
    "the Python program prints the same document",
    { skip: existsSync(PYTHON) ? false : "no .venv" },
    async () => {
      assert.ok(doc, "the TypeScript run came first");
      assert.deepEqual(await scenario(PYTHON, ["-m", "tests.contract.scenario_python"]), doc);
    },
  );
});
