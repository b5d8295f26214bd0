/** A fracture's fragments as an async iterator over the frame stream. */

import { RequestTimeoutError, StreamError } from "./errors.js";
import { FRAMES_MEDIA_TYPE, FrameDecoder, type Frame } from "./frames.js";
import type { ConvexShape, FragmentMeta, Hull, StreamHeader, StreamTrailer, Vec3 } from "./types.js";

type Quat = readonly [number, number, number, number];

function numbers(value: unknown, count: number, what: string): number[] {
  if (!Array.isArray(value) || value.length !== count || !value.every((x) => Number.isFinite(x))) {
    throw new StreamError(`fragment metadata: ${what} is not ${count} numbers`);
  }
  return value.map(Number);
}

function vec3(value: unknown, what: string): Vec3 {
  const [x, y, z] = numbers(value, 3, what) as [number, number, number];
  return [x, y, z];
}

function quat(value: unknown, what: string): Quat {
  const [x, y, z, w] = numbers(value, 4, what) as [number, number, number, number];
  return [x, y, z, w];
}

/** A metadata hull as typed arrays (a malformed one throws a `StreamError`). */
function convexShape(hull: Hull): ConvexShape {
  const vertices = Array.isArray(hull?.vertices) ? hull.vertices : [];
  const triangles = Array.isArray(hull?.triangles) ? hull.triangles : [];
  const points = new Float32Array(vertices.flatMap((v) => numbers(v, 3, "a shape vertex")));
  const indices = new Uint32Array(triangles.flatMap((t) => numbers(t, 3, "a shape triangle")));
  if (indices.some((i) => !Number.isInteger(i) || i >= vertices.length)) {
    throw new StreamError("fragment metadata: a shape triangle names a vertex it does not have");
  }
  return { points, indices };
}

/** One fragment: its metadata (ID, cell, mass properties, hulls, bonds, velocities) and GLB. */
export class Fragment {
  constructor(
    readonly meta: FragmentMeta,
    readonly glb: Uint8Array,
  ) {}

  /** The fragment's ID (fracture it again with `fractureFragment`). */
  get id(): string {
    return String(this.meta.id);
  }

  /** The mesh or fragment it was cut from. */
  get parentId(): string | null {
    const value = this.meta.parent_id;
    return value === undefined || value === null ? null : String(value);
  }

  /** Its pattern cell (-1 for a remainder piece). */
  get cell(): number {
    return Number(this.meta.cell);
  }

  /** Its volume. */
  get volume(): number {
    return Number(this.meta.volume);
  }

  /** Its mass. */
  get mass(): number {
    return Number(this.meta.mass);
  }

  /** Its centre of mass (mesh coordinates): the origin of its shapes and GLB node. */
  get centerOfMass(): Vec3 {
    return vec3(this.meta.center_of_mass, "center_of_mass");
  }

  /** Its principal moments of inertia (about the centre of mass). */
  get inertiaDiagonal(): Vec3 {
    return vec3(this.meta.inertia_diagonal, "inertia_diagonal");
  }

  /** The quaternion `[x, y, z, w]` of its principal axes in the mesh axes. */
  get inertiaOrientation(): Quat {
    return quat(this.meta.inertia_orientation, "inertia_orientation");
  }

  /** Its suggested initial velocity. */
  get linearVelocity(): Vec3 {
    return vec3(this.meta.linear_velocity, "linear_velocity");
  }

  /** Its suggested initial angular velocity (radians per second, mesh axes). */
  get angularVelocity(): Vec3 {
    return vec3(this.meta.angular_velocity, "angular_velocity");
  }

  /** Its compound collision shape: the convex pieces, relative to the centre of mass. */
  get shapes(): ConvexShape[] {
    return (Array.isArray(this.meta.hulls) ? this.meta.hulls : []).map(convexShape);
  }
}

/** Header and trailer of a fracture stream, filled in as frames arrive. */
export class StreamState {
  header: StreamHeader | null = null;
  trailer: StreamTrailer | null = null;
  fragments = 0;

  /** Apply one frame; a fragment to hand out, or `null`. */
  accept(frame: Frame): Fragment | null {
    if (frame.kind === "HEAD") {
      if (this.header !== null) throw new StreamError("second HEAD frame in the stream");
      this.header = frame.meta as StreamHeader;
      return null;
    }
    if (this.header === null) throw new StreamError(`stream starts with ${frame.kind}, not HEAD`);
    if (this.trailer !== null) throw new StreamError(`${frame.kind} frame after TAIL`);
    if (frame.kind === "FRAG") {
      this.fragments += 1;
      return new Fragment(frame.meta as FragmentMeta, frame.binary);
    }
    if (frame.kind === "TAIL") {
      this.trailer = frame.meta as StreamTrailer;
      return null;
    }
    const detail = frame.meta["detail"] ?? "the fracture failed";
    throw new StreamError(`fracture failed mid-stream: ${String(detail)}`, frame.meta);
  }
}

/** Aborts a request after `ms` of silence; `touch()` restarts the count. */
export class Watchdog {
  readonly controller = new AbortController();
  private timer: ReturnType<typeof setTimeout> | undefined;
  private readonly unlink: () => void;

  constructor(
    private readonly ms: number | undefined,
    private readonly what: string,
    signal?: AbortSignal,
  ) {
    if (signal?.aborted) {
      this.controller.abort(signal.reason);
      this.unlink = () => {};
    } else if (signal) {
      const forward = (): void => this.controller.abort(signal.reason);
      signal.addEventListener("abort", forward, { once: true });
      this.unlink = () => signal.removeEventListener("abort", forward);
    } else {
      this.unlink = () => {};
    }
    this.touch();
  }

  get signal(): AbortSignal {
    return this.controller.signal;
  }

  /** Restart the timeout (data arrived). */
  touch(): void {
    if (this.ms === undefined || this.ms <= 0 || this.ms === Infinity) return;
    if (this.timer !== undefined) clearTimeout(this.timer);
    this.timer = setTimeout(() => {
      this.controller.abort(new RequestTimeoutError(`${this.what}: no answer within ${this.ms} ms`));
    }, this.ms);
  }

  /** Stop counting until the next `touch()` (nothing is being waited for). */
  pause(): void {
    if (this.timer !== undefined) clearTimeout(this.timer);
    this.timer = undefined;
  }

  /** Stop watching (the request is done). */
  done(): void {
    if (this.timer !== undefined) clearTimeout(this.timer);
    this.timer = undefined;
    this.unlink();
  }

  /** The abort reason when the request was aborted (timeout or the caller's signal). */
  reason(): unknown {
    return this.signal.aborted ? this.signal.reason : undefined;
  }
}

/**
 * The fragments of a fracture as an async iterator (`for await (const f of stream)`).
 *
 * Get one with `await client.fracture(...)`: `header` (and so `resultId`) is available
 * then, `trailer` after the last fragment. Each fragment is handed out as soon as its
 * FRAG frame has arrived. Exhausting the iterator, breaking out of the loop or `close()`
 * releases the connection. A FAIL frame, a malformed frame or a stream cut off before
 * its TAIL throws a `StreamError`.
 */
export class FractureStream implements AsyncIterable<Fragment> {
  readonly state = new StreamState();
  private readonly decoder = new FrameDecoder();
  private readonly queue: Fragment[] = [];
  private readonly reader: ReadableStreamDefaultReader<Uint8Array>;
  private closed = false;
  private delivered = 0;
  private iterator: AsyncGenerator<Fragment, void, undefined> | null = null;

  private constructor(
    body: ReadableStream<Uint8Array>,
    private readonly watchdog: Watchdog,
  ) {
    this.reader = body.getReader();
  }

  /** Start reading `response` (a 200 frame stream) up to and including its HEAD frame. */
  static async open(response: Response, watchdog: Watchdog): Promise<FractureStream> {
    const media = (response.headers.get("content-type") ?? "").split(";")[0]!.trim();
    if (media !== "" && media !== FRAMES_MEDIA_TYPE) {
      watchdog.done();
      await response.body?.cancel().catch(() => {});
      throw new StreamError(`expected a ${FRAMES_MEDIA_TYPE} response, got ${media}`);
    }
    if (response.body === null) {
      watchdog.done();
      throw new StreamError("the fragment stream has no body");
    }
    const stream = new FractureStream(response.body, watchdog);
    try {
      while (stream.state.header === null) {
        if (!(await stream.pump())) throw new StreamError("the fragment stream ended before its HEAD frame");
      }
    } catch (error) {
      await stream.close();
      throw error;
    }
    return stream;
  }

  /** The HEAD frame (schema, version, mesh, pattern and result IDs, cells). */
  get header(): StreamHeader {
    return this.state.header!;
  }

  /** The TAIL frame, once reached (`status`, `fragments`, `timings`). */
  get trailer(): StreamTrailer | null {
    return this.state.trailer;
  }

  /** The stored result's ID (for `downloadResult`). */
  get resultId(): string | null {
    const value = this.state.header?.result;
    return value === undefined || value === null ? null : String(value);
  }

  /** Fragments handed out so far. */
  get fragmentCount(): number {
    return this.delivered;
  }

  [Symbol.asyncIterator](): AsyncIterator<Fragment> {
    this.iterator ??= this.iterate();
    return this.iterator;
  }

  /** Every remaining fragment, in stream order. */
  async toArray(): Promise<Fragment[]> {
    const all: Fragment[] = [];
    for await (const fragment of this) all.push(fragment);
    return all;
  }

  /** Release the connection (stops reading; the rest of the stream is discarded). */
  async close(): Promise<void> {
    if (this.closed) return;
    this.closed = true;
    this.watchdog.done();
    await this.reader.cancel().catch(() => {});
  }

  async [Symbol.asyncDispose](): Promise<void> {
    await this.close();
  }

  private async *iterate(): AsyncGenerator<Fragment, void, undefined> {
    try {
      for (;;) {
        while (this.queue.length > 0) {
          this.delivered += 1;
          yield this.queue.shift()!;
        }
        if (this.state.trailer !== null) return;
        if (this.closed) throw new StreamError("the fragment stream was closed before its TAIL frame");
        if (!(await this.pump())) {
          const left = this.decoder.pending;
          const inside = left > 0 ? ` (${left} bytes of an unfinished frame)` : "";
          throw new StreamError(`the fragment stream ended before its TAIL frame${inside}`);
        }
      }
    } finally {
      await this.close();
    }
  }

  /**
   * The next chunk, or the abort reason as soon as the request is aborted (even by a
   * `fetch` whose body does not watch the signal). The timeout counts only while a read
   * waits: a slow consumer between two fragments is not a silent server.
   */
  private read(): Promise<Awaited<ReturnType<typeof this.reader.read>>> {
    const signal = this.watchdog.signal;
    if (signal.aborted) return Promise.reject(signal.reason);
    this.watchdog.touch();
    return new Promise((resolve, reject) => {
      const abort = (): void => {
        reject(signal.reason);
        this.reader.cancel(signal.reason).catch(() => {});
      };
      signal.addEventListener("abort", abort, { once: true });
      this.reader.read().then(
        (chunk) => {
          signal.removeEventListener("abort", abort);
          resolve(chunk);
        },
        (error: unknown) => {
          signal.removeEventListener("abort", abort);
          reject(error);
        },
      );
    });
  }

  /** Read one chunk and decode what it completes; `false` at the end of the body. */
  private async pump(): Promise<boolean> {
    let chunk: Awaited<ReturnType<typeof this.reader.read>>;
    try {
      chunk = await this.read();
    } catch (error) {
      const reason = this.watchdog.reason();
      if (reason !== undefined) throw reason;
      throw new StreamError(`the fragment stream broke: ${(error as Error).message}`, undefined, {
        cause: error,
      });
    }
    this.watchdog.pause();
    if (chunk.done) return false;
    for (const frame of this.decoder.feed(chunk.value)) {
      const fragment = this.state.accept(frame);
      if (fragment !== null) this.queue.push(fragment);
    }
    return true;
  }
}
