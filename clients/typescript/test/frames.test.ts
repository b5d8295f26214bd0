/** The frame decoder and the fracture stream on synthetic bytes (no server needed). */

import assert from "node:assert/strict";
import { describe, test } from "node:test";

import {
  ApiError,
  AuthError,
  CleaveClient,
  FrameDecoder,
  NotFoundError,
  OverloadedError,
  RequestTimeoutError,
  StreamError,
  TransportError,
  encodeFrame,
  type Frame,
} from "../src/index.js";
import { chunkedBody, concat, fakeFetch, frameResponse, split, syntheticFrames } from "./helpers.js";

function decodeAll(pieces: Uint8Array[]): { frames: Frame[]; pending: number } {
  const decoder = new FrameDecoder();
  const frames = pieces.flatMap((piece) => decoder.feed(piece));
  return { frames, pending: decoder.pending };
}

/** A client whose every fracture answers with `body` (a frame stream). */
function streamingClient(
  body: () => ReadableStream<Uint8Array> | Uint8Array,
  timeoutMs?: number,
): CleaveClient {
  const { fetch } = fakeFetch(() => frameResponse(body()));
  return new CleaveClient(
    "http://cleave.invalid",
    timeoutMs === undefined ? { fetch } : { fetch, timeoutMs },
  );
}

describe("FrameDecoder", () => {
  const { frames, bytes } = syntheticFrames(5);
  const whole = concat(bytes);

  test("decodes a whole stream in one piece", () => {
    const out = decodeAll([whole]);
    assert.deepEqual(out.frames, frames);
    assert.equal(out.pending, 0);
  });

  for (const sizes of [[1], [5, 11], [12], [13, 1, 64], [4096]]) {
    test(`decodes the same frames from pieces of ${sizes.join(",")} bytes`, () => {
      const out = decodeAll(split(whole, sizes));
      assert.deepEqual(out.frames, frames);
      assert.equal(out.pending, 0);
    });
  }

  test("hands out each frame as soon as its last byte arrives", () => {
    const decoder = new FrameDecoder();
    const first = bytes[0]!;
    assert.deepEqual(decoder.feed(first.subarray(0, first.byteLength - 1)), []);
    assert.equal(decoder.pending, first.byteLength - 1);
    const [head] = decoder.feed(first.subarray(first.byteLength - 1));
    assert.equal(head?.kind, "HEAD");
    assert.equal(decoder.pending, 0);
  });

  test("binary parts are copies that do not alias the fed chunks", () => {
    const input = whole.slice();
    const out = decodeAll([input]);
    input.fill(0);
    assert.deepEqual(out.frames, frames);
    assert.equal(out.frames[1]!.binary.byteOffset, 0);
  });

  test("rejects a stream that is not a frame stream", () => {
    const decoder = new FrameDecoder();
    assert.throws(() => decoder.feed(new TextEncoder().encode('{"not": "frames"}')), StreamError);
  });

  test("rejects a frame whose JSON part is not valid JSON", () => {
    const bad = encodeFrame("HEAD", {});
    bad.set(new TextEncoder().encode("{x"), 12);
    assert.throws(() => new FrameDecoder().feed(bad), /malformed HEAD frame/);
  });

  test("rejects a frame whose JSON part is not an object", () => {
    const json = new TextEncoder().encode("[1,2]");
    const bad = new Uint8Array(12 + json.byteLength);
    bad.set(new TextEncoder().encode("TAIL"));
    new DataView(bad.buffer).setUint32(4, json.byteLength, true);
    bad.set(json, 12);
    assert.throws(() => new FrameDecoder().feed(bad), /not an object/);
  });
});

describe("FractureStream", () => {
  const { frames, bytes } = syntheticFrames(4);
  const whole = concat(bytes);

  test("yields every fragment with header, trailer and result ID", async () => {
    const cleave = streamingClient(() => chunkedBody(split(whole, [7, 300])));
    const stream = await cleave.fracture("mesh_1", "pat_1", [0, 0, 0]);
    assert.equal(stream.header.cells, 4);
    assert.equal(stream.resultId, "res_abc");
    const before = stream.trailer;
    assert.equal(before, null);
    const got = await stream.toArray();
    assert.deepEqual(
      got.map((f) => [f.id, f.cell, f.glb]),
      frames.filter((f) => f.kind === "FRAG").map((f) => [f.meta["id"], f.meta["cell"], f.binary]),
    );
    assert.equal(stream.trailer?.fragments, 4);
    assert.equal(stream.fragmentCount, 4);
  });

  test("a FAIL frame after some fragments throws a StreamError with the problem", async () => {
    const problem = {
      type: "urn:cleave:problem:engine-error",
      title: "Fracture failed",
      status: 500,
      detail: "boom",
    };
    const body = concat([bytes[0]!, bytes[1]!, encodeFrame("FAIL", problem)]);
    const stream = await streamingClient(() => chunkedBody(split(body, [50]))).fracture("m", "p", [0, 0, 0]);
    const seen: string[] = [];
    await assert.rejects(
      (async () => {
        for await (const fragment of stream) seen.push(fragment.id);
      })(),
      (error: unknown) => {
        assert.ok(error instanceof StreamError);
        assert.match(error.message, /fracture failed mid-stream: boom/);
        assert.deepEqual(error.problem, problem);
        return true;
      },
    );
    assert.deepEqual(seen, ["frg_0"]);
  });

  test("a stream cut off inside a FRAG throws after the whole fragments", async () => {
    const body = concat([bytes[0]!, bytes[1]!, bytes[2]!.subarray(0, 40)]);
    const stream = await streamingClient(() => chunkedBody(split(body, [33]))).fracture("m", "p", [0, 0, 0]);
    const seen: string[] = [];
    await assert.rejects(
      (async () => {
        for await (const fragment of stream) seen.push(fragment.id);
      })(),
      /ended before its TAIL frame \(40 bytes of an unfinished frame\)/,
    );
    assert.deepEqual(seen, ["frg_0"]);
  });

  test("a stream that stops between frames without a TAIL throws", async () => {
    const body = concat(bytes.slice(0, -1));
    const stream = await streamingClient(() => body).fracture("m", "p", [0, 0, 0]);
    await assert.rejects(stream.toArray(), /ended before its TAIL frame$/);
  });

  test("a stream that does not start with HEAD is refused when opened", async () => {
    const cleave = streamingClient(() => concat(bytes.slice(1)));
    await assert.rejects(cleave.fracture("m", "p", [0, 0, 0]), /starts with FRAG, not HEAD/);
  });

  test("an empty body is refused when opened", async () => {
    await assert.rejects(
      streamingClient(() => new Uint8Array(0)).fracture("m", "p", [0, 0, 0]),
      /before its HEAD/,
    );
  });

  test("a frame after TAIL is an error; a second HEAD too", async () => {
    // what follows the TAIL in the same chunk is still checked (here: when opened)
    const after = streamingClient(() => concat([...bytes, bytes[1]!]));
    await assert.rejects(after.fracture("m", "p", [0, 0, 0]), /FRAG frame after TAIL/);
    // a later chunk is never read: the TAIL ends the stream and releases the connection
    let cancelled = false;
    const later = streamingClient(() =>
      chunkedBody([...bytes, bytes[1]!], { onCancel: () => (cancelled = true) }),
    );
    assert.equal((await (await later.fracture("m", "p", [0, 0, 0])).toArray()).length, 4);
    assert.ok(cancelled);
    const twice = streamingClient(() => concat([bytes[0]!, bytes[0]!]));
    await assert.rejects(twice.fracture("m", "p", [0, 0, 0]), /second HEAD/);
  });

  test("a response of another media type is refused", async () => {
    const { fetch } = fakeFetch(
      () => new Response("{}", { headers: { "content-type": "application/json" } }),
    );
    const cleave = new CleaveClient("http://cleave.invalid", { fetch });
    await assert.rejects(
      cleave.fracture("m", "p", [0, 0, 0]),
      /expected a application\/vnd.cleave.fragments/,
    );
  });

  test("breaking out of the loop cancels the body", async () => {
    let cancelled = false;
    const cleave = streamingClient(() =>
      chunkedBody(bytes, { stall: true, onCancel: () => (cancelled = true) }),
    );
    const stream = await cleave.fracture("m", "p", [0, 0, 0]);
    for await (const fragment of stream) {
      assert.equal(fragment.id, "frg_0");
      break;
    }
    assert.ok(cancelled);
    assert.equal(stream.fragmentCount, 1);
  });

  test("a stream that falls silent times out", async () => {
    const cleave = streamingClient(() => chunkedBody(bytes.slice(0, 2), { stall: true }), 200);
    const stream = await cleave.fracture("m", "p", [0, 0, 0]);
    await assert.rejects(stream.toArray(), RequestTimeoutError);
  });

  test("a slow consumer is not a silent server", async () => {
    const cleave = streamingClient(() => chunkedBody(bytes), 100);
    const stream = await cleave.fracture("m", "p", [0, 0, 0]);
    await new Promise((done) => setTimeout(done, 150));
    let count = 0;
    for await (const _ of stream) {
      count += 1;
      await new Promise((done) => setTimeout(done, 150));
    }
    assert.equal(count, 4);
  });

  test("the caller's AbortSignal stops the reading", async () => {
    const controller = new AbortController();
    const cleave = streamingClient(() => chunkedBody(bytes.slice(0, 2), { stall: true }));
    const stream = await cleave.fracture("m", "p", [0, 0, 0], { signal: controller.signal });
    setTimeout(() => controller.abort(new Error("enough")), 50);
    await assert.rejects(stream.toArray(), /enough/);
  });

  test("sends the fracture body and Accept header", async () => {
    const { fetch, requests } = fakeFetch(() => frameResponse(whole));
    const cleave = new CleaveClient("http://cleave.invalid/", { fetch, apiKey: "secret" });
    await (await cleave.fracture("mesh_1", "uniform-200", [1, 2, 3], { seed: 4, radius: 0.5 })).toArray();
    const [request] = requests;
    assert.equal(request?.url.href, "http://cleave.invalid/v1/meshes/mesh_1/fracture");
    const headers = new Headers(request?.init.headers);
    assert.equal(headers.get("accept"), "application/vnd.cleave.fragments");
    assert.equal(headers.get("x-api-key"), "secret");
    assert.deepEqual(JSON.parse(String(request?.init.body)), {
      pattern: "uniform-200",
      impact: [1, 2, 3],
      seed: 4,
      radius: 0.5,
    });
  });
});

describe("errors", () => {
  const problem = (status: number, extra: Record<string, unknown> = {}): Response =>
    new Response(
      JSON.stringify({ type: "urn:cleave:problem:x", title: "T", status, detail: "D", ...extra }),
      {
        status,
        headers: { "content-type": "application/problem+json", "retry-after": "3" },
      },
    );

  test("a problem response becomes the ApiError subclass for its status", async () => {
    for (const [status, Class] of [
      [401, AuthError],
      [404, NotFoundError],
      [503, OverloadedError],
      [409, ApiError],
    ] as const) {
      const { fetch } = fakeFetch(() => problem(status, { extra: 1 }));
      const error = await new CleaveClient("http://x.invalid", { fetch })
        .getMesh("m")
        .catch((e: unknown) => e);
      assert.ok(error instanceof Class, `${status}`);
      assert.ok(error instanceof ApiError);
      assert.equal(error.status, status);
      assert.equal(error.type, "urn:cleave:problem:x");
      assert.equal(error.slug, "x");
      assert.equal(error.title, "T");
      assert.equal(error.detail, "D");
      assert.equal(error.problem["extra"], 1);
      assert.equal(error.message, `${status} T: D`);
    }
  });

  test("OverloadedError reads Retry-After", async () => {
    const { fetch } = fakeFetch(() => problem(503));
    const error = await new CleaveClient("http://x.invalid", { fetch }).ready().catch((e: unknown) => e);
    assert.ok(error instanceof OverloadedError);
    assert.equal(error.retryAfter, 3);
  });

  test("an error without a problem body still carries a problem", async () => {
    const { fetch } = fakeFetch(
      () => new Response("upstream down", { status: 502, statusText: "Bad Gateway" }),
    );
    const error = await new CleaveClient("http://x.invalid", { fetch }).health().catch((e: unknown) => e);
    assert.ok(error instanceof ApiError);
    assert.equal(error.status, 502);
    assert.equal(error.type, "about:blank");
    assert.equal(error.title, "Bad Gateway");
    assert.equal(error.detail, "upstream down");
  });

  test("a refused connection is a TransportError", async () => {
    const error = await new CleaveClient("http://127.0.0.1:9").health().catch((e: unknown) => e);
    assert.ok(error instanceof TransportError, String(error));
    assert.match(error.message, /GET http:\/\/127.0.0.1:9\/healthz/);
  });

  test("an already aborted signal rejects with its reason", async () => {
    const { fetch } = fakeFetch(() => new Response("{}"));
    const reason = new Error("cancelled");
    const call = new CleaveClient("http://x.invalid", { fetch }).health({
      signal: AbortSignal.abort(reason),
    });
    await assert.rejects(call, (error) => error === reason);
  });
});

describe("Fragment physics", () => {
  const tet = {
    vertices: [
      [0, 0, 0],
      [1, 0, 0],
      [0, 1, 0],
      [0, 0, 1],
    ],
    triangles: [
      [0, 2, 1],
      [0, 1, 3],
      [0, 3, 2],
      [1, 2, 3],
    ],
  };
  const moved = { ...tet, vertices: tet.vertices.map(([x, y, z]) => [x! + 2, y!, z!]) };
  const meta = {
    id: "frg_0",
    schema: 2,
    mass: 2,
    center_of_mass: [1, 2, 3],
    inertia_diagonal: [1, 2, 3],
    inertia_orientation: [0, 0, 0.6, 0.8],
    linear_velocity: [0, -1, 0],
    angular_velocity: [0, 0, 2],
    hulls: [tet, moved],
  };

  function fragmentOf(fragMeta: Record<string, unknown>): Promise<import("../src/index.js").Fragment[]> {
    const body = concat([
      encodeFrame("HEAD", {
        schema: "cleave.fragments",
        version: 1,
        mesh: "m",
        pattern: "p",
        result: "r",
        cells: 1,
      }),
      encodeFrame("FRAG", fragMeta, new Uint8Array(4)),
      encodeFrame("TAIL", { status: "ok", fragments: 1 }),
    ]);
    return streamingClient(() => body)
      .fracture("m", "p", [0, 0, 0])
      .then((stream) => stream.toArray());
  }

  test("exposes the compound shapes as typed arrays and the mass properties", async () => {
    const [fragment] = await fragmentOf(meta);
    assert.equal(fragment!.mass, 2);
    assert.deepEqual(fragment!.centerOfMass, [1, 2, 3]);
    assert.deepEqual(fragment!.inertiaDiagonal, [1, 2, 3]);
    assert.deepEqual(fragment!.inertiaOrientation, [0, 0, 0.6, 0.8]);
    assert.deepEqual(fragment!.linearVelocity, [0, -1, 0]);
    assert.deepEqual(fragment!.angularVelocity, [0, 0, 2]);
    const shapes = fragment!.shapes;
    assert.equal(shapes.length, 2); // any number of convex pieces
    assert.ok(shapes[0]!.points instanceof Float32Array && shapes[0]!.indices instanceof Uint32Array);
    assert.deepEqual(Array.from(shapes[0]!.points), tet.vertices.flat());
    assert.deepEqual(Array.from(shapes[0]!.indices), tet.triangles.flat());
    assert.deepEqual(Array.from(shapes[1]!.points.subarray(0, 3)), [2, 0, 0]);
  });

  test("a shape naming a vertex it lacks is a StreamError", async () => {
    const [fragment] = await fragmentOf({
      ...meta,
      hulls: [{ vertices: [[0, 0, 0]], triangles: [[0, 1, 2]] }],
    });
    assert.throws(() => fragment!.shapes, StreamError);
    const [none] = await fragmentOf({ ...meta, center_of_mass: [1, 2] });
    assert.throws(() => none!.centerOfMass, /center_of_mass is not 3 numbers/);
  });
});
