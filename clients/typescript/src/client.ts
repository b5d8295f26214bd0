/** The Cleave client: one method per operation of the HTTP API (Node 20 `fetch`). */

import {
  ApiError,
  CleaveClientError,
  JobFailedError,
  JobTimeoutError,
  TransportError,
  errorFor,
  type ProblemDetails,
} from "./errors.js";
import { FRAMES_MEDIA_TYPE } from "./frames.js";
import { FractureStream, Watchdog } from "./stream.js";
import type {
  FractureOptions,
  FractureRequest,
  FragmentMeta,
  Health,
  JobInfo,
  MeshInfo,
  MeshList,
  MeshUploadQuery,
  PatternCells,
  PatternInfo,
  PatternKind,
  PatternList,
  PatternParams,
  PatternRef,
  Ready,
  ResultInfo,
  SwapAnswer,
  SwapRequest,
  VariantRequest,
  VariantSetInfo,
  VariantSetList,
  Vec3,
} from "./types.js";

export const GLB_MEDIA_TYPE = "model/gltf-binary";
export const PATTERN_MEDIA_TYPE = "application/vnd.cleave.pattern";

/** Upload media types by file extension (or the explicit `format`). */
export const MESH_MEDIA_TYPES: Readonly<Record<string, string>> = {
  obj: "model/obj",
  stl: "model/stl",
  ply: "model/ply",
  glb: "model/gltf-binary",
  gltf: "model/gltf+json",
};

/** File contents, or a path to read them from (Node). */
export type BinaryInput = Uint8Array | ArrayBuffer | Blob | string;

/** A job's progress, 0…1, reported whenever it changes. */
export type ProgressCallback = (fraction: number, job: JobInfo) => void;

export interface ClientOptions {
  /** Sent as `X-API-Key` (writes need it when the server has one). */
  apiKey?: string;
  /** Per-request timeout in ms; for a fracture stream, the longest silence (default 60 s). */
  timeoutMs?: number;
  /** Extra headers on every request. */
  headers?: Record<string, string>;
  /** The `fetch` to use (default: the global one). */
  fetch?: typeof globalThis.fetch;
}

export interface RequestOptions {
  /** Abort the request (and a fracture stream's reading). */
  signal?: AbortSignal;
  /** This request's timeout in ms (overrides the client's). */
  timeoutMs?: number;
}

export interface CreatePatternOptions extends RequestOptions {
  seed?: number;
  region?: "cube" | "sphere";
  /** Kind-specific parameters (`bias`, `clusters`, `dims`, `points`, …). */
  params?: Record<string, unknown>;
}

export interface WaitOptions extends RequestOptions {
  progress?: ProgressCallback;
  /** Give up (`JobTimeoutError`) after this many ms (default 10 min). */
  jobTimeoutMs?: number;
  /** Between two polls, ms (default 100). */
  pollMs?: number;
}

export interface MeshUploadOptions extends WaitOptions {
  /** A name stored with the mesh. */
  name?: string;
  /** `obj`, `stl`, `ply`, `glb` or `gltf`; default: from the file name. */
  format?: string;
  maxHullVertices?: number;
}

export interface FractureParams extends RequestOptions {
  direction?: Vec3;
  radius?: number;
  scale?: number;
  seed?: number;
  options?: FractureOptions;
}

export interface VariantParams extends WaitOptions {
  seed?: number;
  radius?: number;
  scale?: number;
  options?: FractureOptions;
}

export interface SwapParams extends RequestOptions {
  direction?: Vec3;
  /** A variant set (default: the mesh's newest). */
  setId?: string;
}

interface Call {
  query?: Record<string, string | number | null | undefined>;
  json?: unknown;
  body?: Uint8Array | Blob;
  contentType?: string;
  accept?: string;
}

type Sent = { response: Response; watchdog: Watchdog };

/**
 * A Cleave client.
 *
 * ```ts
 * const cleave = new CleaveClient("http://127.0.0.1:8000", { apiKey });
 * const mesh = await cleave.uploadMesh("bunny.obj", { progress: (p) => console.log(p) });
 * const stream = await cleave.fracture(mesh.id, "uniform-200", [0, 0.1, 0]);
 * for await (const fragment of stream) console.log(fragment.id, fragment.glb.byteLength);
 * const glb = await cleave.downloadResult(stream.resultId!);
 * ```
 *
 * Failed requests throw `ApiError` subclasses carrying the problem details.
 */
export class CleaveClient {
  readonly baseUrl: string;
  private readonly apiKey: string | undefined;
  private readonly timeoutMs: number;
  private readonly extraHeaders: Record<string, string>;
  private readonly fetchImpl: typeof globalThis.fetch;

  constructor(baseUrl = "http://127.0.0.1:8000", options: ClientOptions = {}) {
    this.baseUrl = baseUrl.replace(/\/+$/, "");
    this.apiKey = options.apiKey;
    this.timeoutMs = options.timeoutMs ?? 60_000;
    this.extraHeaders = { ...options.headers };
    this.fetchImpl = options.fetch ?? globalThis.fetch.bind(globalThis);
  }

  // -- service --------------------------------------------------------------------------

  /** `GET /healthz`. */
  health(opts?: RequestOptions): Promise<Health> {
    return this.json("GET", "/healthz", {}, opts);
  }

  /** `GET /readyz` (throws `OverloadedError` while warming up). */
  ready(opts?: RequestOptions): Promise<Ready> {
    return this.json("GET", "/readyz", {}, opts);
  }

  // -- patterns -------------------------------------------------------------------------

  /** Generate a pattern on the service; its metadata. */
  createPattern(spec: PatternParams, opts?: RequestOptions): Promise<PatternInfo>;
  createPattern(kind: PatternKind, cells?: number | null, opts?: CreatePatternOptions): Promise<PatternInfo>;
  createPattern(
    kindOrSpec: PatternKind | PatternParams,
    cellsOrOpts?: number | null | RequestOptions,
    maybeOpts?: CreatePatternOptions,
  ): Promise<PatternInfo> {
    if (typeof kindOrSpec !== "string") {
      return this.json("POST", "/v1/patterns", { json: kindOrSpec }, cellsOrOpts as RequestOptions);
    }
    const cells = cellsOrOpts as number | null | undefined;
    const opts = maybeOpts ?? {};
    const body: Record<string, unknown> = {
      kind: kindOrSpec,
      seed: opts.seed ?? 0,
      region: opts.region ?? "cube",
      ...opts.params,
    };
    if (cells !== undefined && cells !== null) body["cells"] = cells;
    return this.json("POST", "/v1/patterns", { json: body }, opts);
  }

  /** Upload a pattern file (`application/vnd.cleave.pattern`); its metadata. */
  async uploadPattern(data: BinaryInput, opts?: RequestOptions): Promise<PatternInfo> {
    const { body } = await readInput(data);
    return this.json("POST", "/v1/patterns", { body, contentType: PATTERN_MEDIA_TYPE }, opts);
  }

  /** Every stored pattern's metadata. */
  async listPatterns(opts?: RequestOptions): Promise<PatternInfo[]> {
    const list: PatternList = await this.json("GET", "/v1/patterns", {}, opts);
    return list.patterns;
  }

  /** A pattern's metadata (by ID; `listPatterns` has the built-ins' names). */
  getPattern(patternId: string, opts?: RequestOptions): Promise<PatternInfo> {
    return this.json("GET", `/v1/patterns/${seg(patternId)}`, {}, opts);
  }

  /** A pattern's file. */
  downloadPattern(patternId: string, opts?: RequestOptions): Promise<Uint8Array> {
    return this.bytes("GET", `/v1/patterns/${seg(patternId)}/file`, {}, opts);
  }

  /** A pattern's cells (sites, volumes, neighbours) and bonds. */
  patternCells(patternId: string, opts?: RequestOptions): Promise<PatternCells> {
    return this.json("GET", `/v1/patterns/${seg(patternId)}/cells`, {}, opts);
  }

  // -- meshes and jobs ------------------------------------------------------------------

  /** Upload a mesh file; its preparation job (`202`) without waiting. */
  async startMeshUpload(data: BinaryInput, opts: MeshUploadOptions = {}): Promise<JobInfo> {
    const { body, name } = await readInput(data);
    const query: MeshUploadQuery = {};
    if (opts.name !== undefined) query.name = opts.name;
    if (opts.format !== undefined) query.format = opts.format;
    if (opts.maxHullVertices !== undefined) query.max_hull_vertices = opts.maxHullVertices;
    const contentType = meshMediaType(name, opts.format);
    return this.json("POST", "/v1/meshes", { body, contentType, query }, opts);
  }

  /** Poll a job until it finishes; `progress(fraction, job)` on every change. */
  async waitJob(jobId: string, opts: WaitOptions = {}): Promise<JobInfo> {
    const limit = opts.jobTimeoutMs ?? 600_000;
    const deadline = Date.now() + limit;
    let last = -1;
    for (;;) {
      const job: JobInfo = await this.json("GET", `/v1/jobs/${seg(jobId)}`, {}, opts);
      if (opts.progress !== undefined && job.progress !== last) {
        last = job.progress;
        opts.progress(last, job);
      }
      if (job.status === "succeeded") return job;
      if (job.status === "failed") throw new JobFailedError(job);
      if (Date.now() > deadline) {
        throw new JobTimeoutError(`job ${jobId} still ${job.status} after ${limit} ms`);
      }
      await sleep(opts.pollMs ?? 100, opts.signal);
    }
  }

  /** Upload a mesh and wait for its preparation; the prepared mesh's metadata. */
  async uploadMesh(data: BinaryInput, opts: MeshUploadOptions = {}): Promise<MeshInfo> {
    const job = await this.startMeshUpload(data, opts);
    const done = await this.waitJob(job.id, opts);
    return this.getMesh(String(done.result?.["mesh_id"]), opts);
  }

  /** A prepared mesh's metadata. */
  getMesh(meshId: string, opts?: RequestOptions): Promise<MeshInfo> {
    return this.json("GET", `/v1/meshes/${seg(meshId)}`, {}, opts);
  }

  /** Every prepared mesh's metadata. */
  async listMeshes(opts?: RequestOptions): Promise<MeshInfo[]> {
    const list: MeshList = await this.json("GET", "/v1/meshes", {}, opts);
    return list.meshes;
  }

  /** A prepared mesh's file (`application/vnd.cleave.prepared-mesh`). */
  downloadMesh(meshId: string, opts?: RequestOptions): Promise<Uint8Array> {
    return this.bytes("GET", `/v1/meshes/${seg(meshId)}/file`, {}, opts);
  }

  /** Delete a prepared mesh. */
  async deleteMesh(meshId: string, opts?: RequestOptions): Promise<void> {
    const { response, watchdog } = await this.send("DELETE", `/v1/meshes/${seg(meshId)}`, {}, opts);
    await finish(watchdog, () => response.arrayBuffer());
  }

  // -- fracture -------------------------------------------------------------------------

  /**
   * Fracture a mesh. Resolves once the stream's HEAD frame has arrived; iterate the
   * result (`for await`) for fragments as they arrive.
   */
  fracture(
    meshId: string,
    pattern: PatternRef,
    impact: Vec3,
    params: FractureParams = {},
  ): Promise<FractureStream> {
    return this.stream(`/v1/meshes/${seg(meshId)}/fracture`, fractureBody(pattern, impact, params), params);
  }

  /** Fracture a fragment of an earlier result again (streamed, as `fracture`). */
  fractureFragment(
    fragmentId: string,
    pattern: PatternRef,
    impact: Vec3,
    params: FractureParams = {},
  ): Promise<FractureStream> {
    const path = `/v1/fragments/${seg(fragmentId)}/fracture`;
    return this.stream(path, fractureBody(pattern, impact, params), params);
  }

  /** Fracture a mesh and get the whole result as one GLB. */
  fractureGlb(
    meshId: string,
    pattern: PatternRef,
    impact: Vec3,
    params: FractureParams = {},
  ): Promise<Uint8Array> {
    const json = fractureBody(pattern, impact, params);
    return this.bytes("POST", `/v1/meshes/${seg(meshId)}/fracture`, { json, accept: GLB_MEDIA_TYPE }, params);
  }

  /** A stored result's metadata (its fragment IDs, engine summary). */
  getResult(resultId: string, opts?: RequestOptions): Promise<ResultInfo> {
    return this.json("GET", `/v1/results/${seg(resultId)}`, {}, opts);
  }

  /** A stored result as one GLB. */
  downloadResult(resultId: string, opts?: RequestOptions): Promise<Uint8Array> {
    return this.bytes("GET", `/v1/results/${seg(resultId)}/glb`, {}, opts);
  }

  /** A stored fragment's metadata. */
  getFragment(fragmentId: string, opts?: RequestOptions): Promise<FragmentMeta> {
    return this.json("GET", `/v1/fragments/${seg(fragmentId)}`, {}, opts);
  }

  /** A stored fragment as GLB. */
  downloadFragment(fragmentId: string, opts?: RequestOptions): Promise<Uint8Array> {
    return this.bytes("GET", `/v1/fragments/${seg(fragmentId)}/glb`, {}, opts);
  }

  // -- swap variants --------------------------------------------------------------------

  /** Start building a variant set; the job (`202`) without waiting. */
  startVariants(
    meshId: string,
    pattern: PatternRef,
    count: number,
    params: VariantParams = {},
  ): Promise<JobInfo> {
    const json: VariantRequest = { pattern, count, seed: params.seed ?? 0 };
    if (params.radius !== undefined) json.radius = params.radius;
    if (params.scale !== undefined) json.scale = params.scale;
    if (params.options !== undefined) json.options = params.options;
    return this.json("POST", `/v1/meshes/${seg(meshId)}/variants`, { json }, params);
  }

  /** Build a variant set and wait for it; its manifest (sites, normals, variant IDs). */
  async buildVariants(
    meshId: string,
    pattern: PatternRef,
    count: number,
    params: VariantParams = {},
  ): Promise<VariantSetInfo> {
    const job = await this.startVariants(meshId, pattern, count, params);
    const done = await this.waitJob(job.id, { jobTimeoutMs: 1_800_000, ...params });
    const setId = String(done.result?.["set_id"]);
    const { sets } = await this.listVariants(meshId, params);
    const found = sets.find((s) => s.id === setId);
    if (found === undefined) throw new CleaveClientError(`variant set ${setId} is not listed for ${meshId}`);
    return found;
  }

  /** A mesh's variant sets and the `current` one. */
  listVariants(meshId: string, opts?: RequestOptions): Promise<VariantSetList> {
    return this.json("GET", `/v1/meshes/${seg(meshId)}/variants`, {}, opts);
  }

  /** The best variant for an impact: `variant_id`, `distance`, `transform`, … */
  swap(meshId: string, impact: Vec3, params: SwapParams = {}): Promise<SwapAnswer> {
    const json: SwapRequest = { impact: vec(impact) };
    if (params.direction !== undefined) json.direction = vec(params.direction);
    if (params.setId !== undefined) json.set = params.setId;
    return this.json("POST", `/v1/meshes/${seg(meshId)}/swap`, { json }, params);
  }

  /** A variant's GLB. */
  downloadVariant(variantId: string, opts?: RequestOptions): Promise<Uint8Array> {
    return this.bytes("GET", `/v1/variants/${seg(variantId)}`, {}, opts);
  }

  // -- plumbing -------------------------------------------------------------------------

  private async json<T>(method: string, path: string, call: Call, opts?: RequestOptions): Promise<T> {
    const { response, watchdog } = await this.send(
      method,
      path,
      { accept: "application/json", ...call },
      opts,
    );
    const data = await finish(watchdog, () => response.json() as Promise<unknown>);
    if (data === null || typeof data !== "object") {
      throw new CleaveClientError(`expected a JSON object from ${method} ${path}`);
    }
    return data as T;
  }

  private async bytes(method: string, path: string, call: Call, opts?: RequestOptions): Promise<Uint8Array> {
    const { response, watchdog } = await this.send(method, path, call, opts);
    return new Uint8Array(await finish(watchdog, () => response.arrayBuffer()));
  }

  private async stream(path: string, json: FractureRequest, opts: RequestOptions): Promise<FractureStream> {
    const { response, watchdog } = await this.send("POST", path, { json, accept: FRAMES_MEDIA_TYPE }, opts);
    return FractureStream.open(response, watchdog);
  }

  /** Send a request; the response if it succeeded, else throw its problem. */
  private async send(method: string, path: string, call: Call, opts: RequestOptions = {}): Promise<Sent> {
    const url = new URL(this.baseUrl + path);
    for (const [key, value] of Object.entries(call.query ?? {})) {
      if (value !== undefined && value !== null) url.searchParams.set(key, String(value));
    }
    const headers = new Headers(this.extraHeaders);
    if (this.apiKey) headers.set("X-API-Key", this.apiKey);
    if (call.accept !== undefined) headers.set("Accept", call.accept);
    let body: Uint8Array | Blob | string | undefined = call.body;
    if (call.json !== undefined) {
      body = JSON.stringify(call.json);
      headers.set("Content-Type", "application/json");
    } else if (call.contentType !== undefined) {
      headers.set("Content-Type", call.contentType);
    }
    const watchdog = new Watchdog(opts.timeoutMs ?? this.timeoutMs, `${method} ${path}`, opts.signal);
    let response: Response;
    try {
      response = await this.fetchImpl(url, { method, headers, body: body ?? null, signal: watchdog.signal });
    } catch (error) {
      watchdog.done();
      const reason = watchdog.reason();
      if (reason !== undefined) throw reason;
      const cause = (error as { cause?: { message?: string } }).cause?.message;
      throw new TransportError(`${method} ${url.href}: ${cause ?? (error as Error).message}`, {
        cause: error,
      });
    }
    if (response.status >= 400) {
      const text = await finish(watchdog, () => response.text());
      throw problemOf(response, text);
    }
    return { response, watchdog };
  }
}

/** The error for a failed response whose body is `text`. */
export function problemOf(response: Response, text: string): ApiError {
  let problem: unknown;
  try {
    problem = JSON.parse(text);
  } catch {
    problem = null;
  }
  if (problem === null || typeof problem !== "object" || Array.isArray(problem)) {
    problem = {
      type: "about:blank",
      title: response.statusText,
      status: response.status,
      detail: text.slice(0, 500),
    };
  }
  return errorFor(response.status, problem as ProblemDetails, response.headers);
}

/** Read a body within the request's watchdog; abort reasons win over read errors. */
async function finish<T>(watchdog: Watchdog, read: () => Promise<T>): Promise<T> {
  try {
    return await read();
  } catch (error) {
    const reason = watchdog.reason();
    if (reason !== undefined) throw reason;
    if (error instanceof SyntaxError)
      throw new CleaveClientError(`malformed JSON response: ${error.message}`);
    throw new TransportError(`reading the response failed: ${(error as Error).message}`, { cause: error });
  } finally {
    watchdog.done();
  }
}

function fractureBody(pattern: PatternRef, impact: Vec3, params: FractureParams): FractureRequest {
  const body: FractureRequest = { pattern, impact: vec(impact), seed: params.seed ?? 0 };
  if (params.direction !== undefined) body.direction = vec(params.direction);
  if (params.radius !== undefined) body.radius = params.radius;
  if (params.scale !== undefined) body.scale = params.scale;
  if (params.options !== undefined) body.options = params.options;
  return body;
}

function vec(v: Vec3): [number, number, number] {
  if (v.length !== 3) throw new TypeError(`expected 3 coordinates, got ${v.length}`);
  return [Number(v[0]), Number(v[1]), Number(v[2])];
}

function seg(id: string): string {
  return encodeURIComponent(id);
}

/** The upload media type for a file name or explicit format. */
export function meshMediaType(name: string | undefined, format: string | undefined): string {
  const dot = name?.lastIndexOf(".") ?? -1;
  const key = format ?? (name !== undefined && dot >= 0 ? name.slice(dot + 1).toLowerCase() : "");
  return MESH_MEDIA_TYPES[key] ?? "application/octet-stream";
}

async function readInput(data: BinaryInput): Promise<{ body: Uint8Array | Blob; name?: string }> {
  if (typeof data === "string") {
    const { readFile } = await import("node:fs/promises");
    const { basename } = await import("node:path");
    return { body: new Uint8Array(await readFile(data)), name: basename(data) };
  }
  if (data instanceof ArrayBuffer) return { body: new Uint8Array(data) };
  if (data instanceof Uint8Array) return { body: data };
  const name = (data as Blob & { name?: unknown }).name;
  return typeof name === "string" ? { body: data, name } : { body: data };
}

function sleep(ms: number, signal?: AbortSignal): Promise<void> {
  return new Promise((resolve, reject) => {
    if (signal?.aborted) {
      reject(signal.reason);
      return;
    }
    const timer = setTimeout(() => {
      signal?.removeEventListener("abort", abort);
      resolve();
    }, ms);
    const abort = (): void => {
      clearTimeout(timer);
      reject(signal!.reason);
    };
    signal?.addEventListener("abort", abort, { once: true });
  });
}
