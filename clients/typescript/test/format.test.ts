/** The sources follow the package's Prettier style (`npm run format` fixes them). */

import assert from "node:assert/strict";
import { spawnSync } from "node:child_process";
import { join } from "node:path";
import { test } from "node:test";

import { PACKAGE_DIR } from "./server.js";

test("sources are formatted (prettier --check)", () => {
  const prettier = join(PACKAGE_DIR, "node_modules/prettier/bin/prettier.cjs");
  const done = spawnSync(process.execPath, [prettier, "--check", "."], {
    cwd: PACKAGE_DIR,
    encoding: "utf8",
  });
  assert.equal(done.status, 0, `run \`npm run format\` in clients/typescript:\n${done.stdout}${done.stderr}`);
});
