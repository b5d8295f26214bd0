/** Starts a real Cleave server for the tests: `<repo>/.venv/bin/cleave serve` on a free port. */

import { spawn, type ChildProcess } from "node:child_process";
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { fileURLToPath } from "node:url";

/** The package directory (`clients/typescript`), from `dist/test/`. */
export const PACKAGE_DIR = resolve(fileURLToPath(new URL(".", import.meta.url)), "../..");
/** The repository root. */
export const REPO_ROOT = resolve(PACKAGE_DIR, "../..");

/** The shared test meshes: `CLEAVE_MESHES`, else `<repo>/../shared/meshes`. */
export function meshesDir(): string {
  return process.env["CLEAVE_MESHES"] ?? resolve(REPO_ROOT, "../shared/meshes");
}

/** The Python of the repository's virtualenv: `CLEAVE_PYTHON`, else `<repo>/.venv/bin/python`. */
export function venvPython(): string {
  return process.env["CLEAVE_PYTHON"] ?? join(REPO_ROOT, ".venv/bin/python");
}

export interface Server {
  url: string;
  apiKey: string;
  stop(): Promise<void>;
}

function freePort(): Promise<number> {
  return new Promise((done, fail) => {
    const probe = createServer();
    probe.once("error", fail);
    probe.listen(0, "127.0.0.1", () => {
      const address = probe.address();
      const port = typeof address === "object" && address !== null ? address.port : 0;
      probe.close(() => done(port));
    });
  });
}

function exited(child: ChildProcess): Promise<void> {
  if (child.exitCode !== null || child.signalCode !== null) return Promise.resolve();
  return new Promise((done) => child.once("exit", () => done()));
}

/** Start the server and wait until `GET /readyz` answers 200 (seeding and warm-up). */
export async function startServer(apiKey = "ts-client-key", readyMs = 180_000): Promise<Server> {
  const cleave = process.env["CLEAVE_BIN"] ?? join(REPO_ROOT, ".venv/bin/cleave");
  if (!existsSync(cleave)) throw new Error(`${cleave} is missing: run \`make setup\` at the repository root`);
  const store = mkdtempSync(join(tmpdir(), "cleave-ts-store-"));
  const port = await freePort();
  const args = [
    "serve",
    "--host",
    "127.0.0.1",
    "--port",
    String(port),
    "--store",
    store,
    "--api-key",
    apiKey,
  ];
  const child = spawn(cleave, args, { stdio: ["ignore", "ignore", "pipe"] });
  let log = "";
  child.stderr!.setEncoding("utf8");
  child.stderr!.on("data", (text: string) => {
    log = (log + text).slice(-20_000);
  });
  const url = `http://127.0.0.1:${port}`;
  const stop = async (): Promise<void> => {
    if (child.exitCode === null && child.signalCode === null) {
      child.kill("SIGTERM");
      const killer = setTimeout(() => child.kill("SIGKILL"), 10_000);
      await exited(child);
      clearTimeout(killer);
    }
    rmSync(store, { recursive: true, force: true });
  };
  const deadline = Date.now() + readyMs;
  for (;;) {
    if (child.exitCode !== null || child.signalCode !== null) {
      await stop();
      throw new Error(
        `cleave serve exited (${child.exitCode ?? child.signalCode}) before it was ready:\n${log}`,
      );
    }
    try {
      const response = await fetch(`${url}/readyz`, { signal: AbortSignal.timeout(5_000) });
      await response.arrayBuffer();
      if (response.status === 200) return { url, apiKey, stop };
    } catch {
      // not listening yet
    }
    if (Date.now() > deadline) {
      await stop();
      throw new Error(`cleave serve was not ready within ${readyMs} ms:\n${log}`);
    }
    await new Promise((done) => setTimeout(done, 250));
  }
}
