/** Shared bits of the tests: the server under test, GLB checks, fakes. */

import assert from "node:assert/strict";
import { existsSync } from "node:fs";
import { join } from "node:path";

import { CleaveClient, encodeFrame, type ClientOptions, type Frame } from "../src/index.js";
import { meshesDir } from "./server.js";

/** The server `npm test` started (or the one `CLEAVE_TEST_URL` names). */
export function liveServer(): { url: string; apiKey: string } | null {
  const url = process.env["CLEAVE_TEST_URL"];
  if (url === undefined) return null;
  return { url, apiKey: process.env["CLEAVE_TEST_API_KEY"] ?? "" };
}

export function client(options: ClientOptions = {}): CleaveClient {
  const live = liveServer();
  assert.ok(live, "CLEAVE_TEST_URL is not set: run the tests with `npm test`");
  return new CleaveClient(live.url, { apiKey: live.apiKey, ...options });
}

export function meshPath(name: string): string {
  return join(meshesDir(), name);
}

/**
 * Why a test against the live server with the shared mesh `name` cannot run (a `skip`
 * reason), or `false`: like the Python suite, a checkout without `../shared/meshes`
 * skips the tests that need a mesh instead of failing them.
 */
export function liveSkip(name = "spot.obj"): string | false {
  if (liveServer() === null) return "CLEAVE_TEST_URL is not set (run `npm test`)";
  if (!existsSync(meshPath(name)))
    return `the shared test mesh ${meshPath(name)} is absent (set CLEAVE_MESHES)`;
  return false;
}

/** Asserts `data` is one GLB: magic "glTF", version 2, its length field = its size. */
export function assertGlb(data: Uint8Array): void {
  assert.ok(data.byteLength >= 20, `a GLB of ${data.byteLength} bytes`);
  assert.equal(new TextDecoder().decode(data.subarray(0, 4)), "glTF");
  const view = new DataView(data.buffer, data.byteOffset, data.byteLength);
  assert.equal(view.getUint32(4, true), 2);
  assert.equal(view.getUint32(8, true), data.byteLength);
}

/** A `fetch` that answers every request with `respond(url, init)`; records requests. */
export function fakeFetch(respond: (url: URL, init: RequestInit) => Response | Promise<Response>): {
  fetch: typeof globalThis.fetch;
  requests: { url: URL; init: RequestInit }[];
} {
  const requests: { url: URL; init: RequestInit }[] = [];
  const fetch = async (input: string | URL | Request, init: RequestInit = {}): Promise<Response> => {
    const url = new URL(input instanceof Request ? input.url : input);
    requests.push({ url, init });
    if (init.signal?.aborted) throw init.signal.reason;
    return respond(url, init);
  };
  return { fetch: fetch as typeof globalThis.fetch, requests };
}

/** A body that yields `chunks` one read at a time (then ends, or stalls with `stall`). */
export function chunkedBody(
  chunks: Uint8Array[],
  { stall = false, onCancel }: { stall?: boolean; onCancel?: () => void } = {},
): ReadableStream<Uint8Array> {
  let index = 0;
  return new ReadableStream<Uint8Array>(
    {
      pull(controller) {
        if (index < chunks.length) {
          controller.enqueue(chunks[index]!);
          index += 1;
        } else if (!stall) {
          controller.close();
        } else {
          return new Promise<void>(() => {});
        }
        return undefined;
      },
      cancel() {
        onCancel?.();
      },
    },
    { highWaterMark: 0 },
  );
}

export function frameResponse(body: ReadableStream<Uint8Array> | Uint8Array): Response {
  return new Response(body, {
    status: 200,
    headers: { "content-type": "application/vnd.cleave.fragments" },
  });
}

/** Frames of a small synthetic fracture: HEAD, `count` FRAGs, TAIL. */
export function syntheticFrames(count: number): { frames: Frame[]; bytes: Uint8Array[] } {
  const frames: Frame[] = [
    {
      kind: "HEAD",
      meta: {
        schema: "cleave.fragments",
        version: 1,
        mesh: "mesh_1",
        pattern: "pat_1",
        result: "res_abc",
        cells: count,
      },
      binary: new Uint8Array(0),
    },
  ];
  for (let i = 0; i < count; i += 1) {
    const glb = new Uint8Array(100 + i * 37).map((_, j) => (j * 7 + i) & 0xff);
    frames.push({
      kind: "FRAG",
      meta: { id: `frg_${i}`, cell: i, triangles: 10 + i, volume: 0.5 },
      binary: glb,
    });
  }
  frames.push({ kind: "TAIL", meta: { status: "ok", fragments: count }, binary: new Uint8Array(0) });
  return { frames, bytes: frames.map((f) => encodeFrame(f.kind, f.meta, f.binary)) };
}

export function concat(parts: Uint8Array[]): Uint8Array {
  const out = new Uint8Array(parts.reduce((n, p) => n + p.byteLength, 0));
  let at = 0;
  for (const part of parts) {
    out.set(part, at);
    at += part.byteLength;
  }
  return out;
}

/** `data` cut into pieces of the given sizes (cycled), the last piece what is left. */
export function split(data: Uint8Array, sizes: number[]): Uint8Array[] {
  const pieces: Uint8Array[] = [];
  let at = 0;
  let i = 0;
  while (at < data.byteLength) {
    const size = Math.max(1, sizes[i % sizes.length]!);
    pieces.push(data.slice(at, at + size));
    at += size;
    i += 1;
  }
  return pieces;
}
