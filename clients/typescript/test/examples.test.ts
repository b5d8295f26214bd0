/** The README's tour (`examples/quickstart.ts`) runs against the real server. */

import assert from "node:assert/strict";
import { execFile } from "node:child_process";
import { join } from "node:path";
import { test } from "node:test";
import { promisify } from "node:util";

import { liveServer, liveSkip, meshPath } from "./helpers.js";
import { PACKAGE_DIR } from "./server.js";

const run = promisify(execFile);

test("examples/quickstart runs", { skip: liveSkip() }, async () => {
  const live = liveServer()!;
  const program = join(PACKAGE_DIR, "dist/examples/quickstart.js");
  const { stdout } = await run(process.execPath, [program, live.url, live.apiKey, meshPath("spot.obj")], {
    timeout: 600_000,
  });
  assert.match(stdout, /^mesh mesh_[0-9a-f]{32} 5856 triangles$/m);
  assert.match(stdout, /^result res_[0-9a-f]+ of 24 cells$/m);
  assert.match(stdout, /^ {2}shape \d+ \d+$/m); // a fragment's convex shapes, typed
  assert.match(stdout, /^set vset_[0-9a-f]{32} swap var_[0-9a-f]+ \d+ bytes$/m);
  assert.match(stdout, /^error 404 urn:cleave:problem:not-found /m);
});
