/**
 * The service, seen from the page: the TypeScript client (clients/typescript, imported as
 * `cleave-client`: bundled from its sources, type-checked against its declarations) for the JSON
 * calls and uploads, its frame decoder for the fracture stream (read here chunk by chunk,
 * so the page can time the frames and count their bytes), and the API key, entered once
 * and kept in sessionStorage.
 */

import {
  ApiError,
  CleaveClient,
  FRAMES_MEDIA_TYPE,
  Fragment,
  FrameDecoder,
  JobFailedError,
  StreamError,
  StreamState,
  problemOf,
  type JobInfo,
  type StreamHeader,
  type StreamTrailer,
} from "cleave-client";

export { ApiError, Fragment, JobFailedError, StreamError };
export type {
  ConvexShape,
  JobInfo,
  MeshInfo,
  PatternCells,
  PatternInfo,
  PatternParams,
  SwapAnswer,
  VariantSetInfo,
  VariantSetList,
} from "cleave-client";

const KEY_ITEM = "cleave.apiKey";

/** What a finished fracture stream measured (times from sending the request, in ms). */
export interface StreamStats {
  header: StreamHeader;
  trailer: StreamTrailer;
  fragments: number;
  bytes: number;
  firstMs: number | null;
  lastMs: number;
}

/** A readable message for any failure: the problem's title and detail when there is one. */
export interface Message {
  title: string;
  detail: string;
}

export class Api {
  /** The service root (the page is served at `<root>/viewer`). */
  readonly root: string;
  client: CleaveClient;
  private key: string;

  constructor(root: string) {
    this.root = root.replace(/\/+$/, "");
    this.key = sessionStorage.getItem(KEY_ITEM) ?? "";
    this.client = this.makeClient();
  }

  get apiKey(): string {
    return this.key;
  }

  /** Use `key` for every write from now on (and remember it for this browser session). */
  setApiKey(key: string): void {
    this.key = key.trim();
    if (this.key === "") sessionStorage.removeItem(KEY_ITEM);
    else sessionStorage.setItem(KEY_ITEM, this.key);
    this.client = this.makeClient();
  }

  /** The service's OpenAPI description (the pattern form is built from its schemas). */
  async openapi(): Promise<Record<string, unknown>> {
    const response = await fetch(`${this.root}/openapi.json`);
    if (response.status >= 400) throw problemOf(response, await response.text());
    return (await response.json()) as Record<string, unknown>;
  }

  /**
   * POST a fracture (`path`: `/v1/meshes/{id}/fracture` or `/v1/fragments/{id}/fracture`)
   * and hand out each fragment as soon as its FRAG frame has arrived.
   */
  async fracture(
    path: string,
    body: Record<string, unknown>,
    onFragment: (fragment: Fragment) => void,
  ): Promise<StreamStats> {
    const started = performance.now();
    const headers: Record<string, string> = {
      Accept: FRAMES_MEDIA_TYPE,
      "Content-Type": "application/json",
    };
    if (this.key !== "") headers["X-API-Key"] = this.key;
    const response = await fetch(this.root + path, {
      method: "POST",
      headers,
      body: JSON.stringify(body),
    });
    if (response.status >= 400) throw problemOf(response, await response.text());
    if (response.body === null) throw new StreamError("the fragment stream has no body");
    const reader = response.body.getReader();
    const decoder = new FrameDecoder();
    const state = new StreamState();
    let bytes = 0;
    let firstMs: number | null = null;
    for (;;) {
      const chunk = await reader.read();
      if (chunk.done) break;
      bytes += chunk.value.byteLength;
      for (const frame of decoder.feed(chunk.value)) {
        const fragment = state.accept(frame);
        if (fragment === null) continue;
        firstMs ??= performance.now() - started;
        onFragment(fragment);
      }
    }
    if (state.header === null || state.trailer === null) {
      throw new StreamError("the fragment stream ended before its TAIL frame");
    }
    return {
      header: state.header,
      trailer: state.trailer,
      fragments: state.fragments,
      bytes,
      firstMs,
      lastMs: performance.now() - started,
    };
  }

  /**
   * Start preparing an uploaded file: a mesh file in its media type (by extension), or a
   * `.zip` holding a mesh with its MTL, textures or glTF buffers.
   */
  async startUpload(file: File, name: string): Promise<JobInfo> {
    if (!/\.zip$/i.test(file.name)) return this.client.startMeshUpload(file, name === "" ? {} : { name });
    const headers: Record<string, string> = { "Content-Type": "application/zip", Accept: "application/json" };
    if (this.key !== "") headers["X-API-Key"] = this.key;
    const query = name === "" ? "" : `?name=${encodeURIComponent(name)}`;
    const response = await fetch(`${this.root}/v1/meshes${query}`, { method: "POST", headers, body: file });
    if (response.status >= 400) throw problemOf(response, await response.text());
    return (await response.json()) as JobInfo;
  }

  private makeClient(): CleaveClient {
    return new CleaveClient(
      this.root,
      this.key === "" ? { timeoutMs: 120_000 } : { apiKey: this.key, timeoutMs: 120_000 },
    );
  }
}

function text(value: unknown): string {
  if (value === undefined || value === null) return "";
  return typeof value === "string" ? value : JSON.stringify(value);
}

/** The problem behind `error` as a title and a detail line. */
export function describe(error: unknown): Message {
  if (error instanceof ApiError) {
    const hint = error.status === 401 ? " Enter the service's API key at the top of the page." : "";
    return { title: `${error.status} ${error.title}`, detail: error.detail + hint };
  }
  if (error instanceof JobFailedError || error instanceof StreamError) {
    const problem = error.problem;
    const title = text(problem["title"]) || (error instanceof JobFailedError ? "Job failed" : "Fracture failed");
    return { title, detail: text(problem["detail"]) || error.message };
  }
  if (error instanceof TypeError && /fetch|network/i.test(error.message)) {
    return { title: "The service cannot be reached", detail: error.message };
  }
  if (error instanceof Error) return { title: error.name, detail: error.message };
  return { title: "Error", detail: text(error) };
}
