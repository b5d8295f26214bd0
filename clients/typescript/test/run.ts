/**
 * `npm test`: start a real Cleave server, run every `*.test.js` with Node's test runner
 * against it (`CLEAVE_TEST_URL`, `CLEAVE_TEST_API_KEY`), one file at a time (they share
 * the server's store), stop the server.
 *
 * With `CLEAVE_TEST_URL` already set, that server is used and none is started.
 * Arguments are passed to `node --test` (e.g. `--test-name-pattern=swap`).
 */

import { spawn } from "node:child_process";
import { readdirSync } from "node:fs";
import { join } from "node:path";
import { fileURLToPath } from "node:url";

import { startServer, type Server } from "./server.js";

const here = fileURLToPath(new URL(".", import.meta.url));
const files = readdirSync(here)
  .filter((name) => name.endsWith(".test.js"))
  .sort()
  .map((name) => join(here, name));

let server: Server | null = null;
const env = { ...process.env };
if (env["CLEAVE_TEST_URL"] === undefined) {
  const started = Date.now();
  server = await startServer();
  process.stderr.write(`cleave serve ready at ${server.url} after ${Date.now() - started} ms\n`);
  env["CLEAVE_TEST_URL"] = server.url;
  env["CLEAVE_TEST_API_KEY"] = server.apiKey;
}

const stopServer = async (): Promise<void> => {
  const running = server;
  server = null;
  await running?.stop();
};
for (const signal of ["SIGINT", "SIGTERM"] as const) {
  process.once(signal, () => {
    void stopServer().then(() => process.exit(130));
  });
}

const code = await new Promise<number>((done) => {
  const runner = spawn(
    process.execPath,
    ["--test", "--test-concurrency=1", ...process.argv.slice(2), ...files],
    {
      stdio: "inherit",
      env,
    },
  );
  runner.once("exit", (status, signal) => done(status ?? (signal ? 1 : 0)));
});
await stopServer();
process.exitCode = code;
