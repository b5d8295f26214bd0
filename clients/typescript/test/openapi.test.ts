/** `src/openapi.ts` is what `npm run generate` makes from the checked-in OpenAPI description. */

import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { delimiter, join } from "node:path";
import { test } from "node:test";

import { PACKAGE_DIR, REPO_ROOT } from "./server.js";

const CHECKED_IN = join(PACKAGE_DIR, "src/openapi.ts");

test("the generate script reads the checked-in description", () => {
  const scripts = JSON.parse(readFileSync(join(PACKAGE_DIR, "package.json"), "utf8")).scripts;
  assert.match(
    scripts.generate,
    /^openapi-typescript \.\.\/\.\.\/openapi\/openapi\.json .*--output src\/openapi\.ts$/,
  );
  assert.ok(readFileSync(join(REPO_ROOT, "openapi/openapi.json"), "utf8").includes('"openapi"'));
});

test("the generated types have not drifted from openapi/openapi.json", () => {
  const scripts = JSON.parse(readFileSync(join(PACKAGE_DIR, "package.json"), "utf8")).scripts;
  const dir = mkdtempSync(join(tmpdir(), "cleave-ts-openapi-"));
  try {
    const fresh = join(dir, "openapi.ts");
    const command = String(scripts.generate).replace("--output src/openapi.ts", `--output '${fresh}'`);
    execFileSync("sh", ["-c", command], {
      cwd: PACKAGE_DIR,
      env: {
        ...process.env,
        PATH: `${join(PACKAGE_DIR, "node_modules/.bin")}${delimiter}${process.env["PATH"] ?? ""}`,
      },
      stdio: ["ignore", "ignore", "pipe"],
    });
    const expected = readFileSync(fresh, "utf8");
    const actual = readFileSync(CHECKED_IN, "utf8");
    assert.ok(
      actual === expected,
      "src/openapi.ts is stale: run `npm run generate` in clients/typescript and commit it",
    );
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});
