/**
 * TypeScript client for the Cleave HTTP service (Node 20 `fetch`, no runtime dependencies).
 *
 * ```ts
 * import { CleaveClient } from "cleave-client";
 *
 * const cleave = new CleaveClient("http://127.0.0.1:8000", { apiKey: process.env.CLEAVE_API_KEY });
 * const mesh = await cleave.uploadMesh("spot.obj", { progress: (p) => console.log(p) });
 * const stream = await cleave.fracture(mesh.id, "uniform-200", [0, 0.1, 0]);
 * for await (const fragment of stream) console.log(fragment.id, fragment.glb.byteLength);
 * ```
 *
 * Errors are `ApiError` subclasses carrying the problem details (`status`, `type`,
 * `title`, `detail`, `problem`); a failed or cut-off stream throws `StreamError`.
 */

export {
  CleaveClient,
  GLB_MEDIA_TYPE,
  MESH_MEDIA_TYPES,
  PATTERN_MEDIA_TYPE,
  meshMediaType,
  problemOf,
  type BinaryInput,
  type ClientOptions,
  type CreatePatternOptions,
  type FractureParams,
  type MeshUploadOptions,
  type ProgressCallback,
  type RequestOptions,
  type SwapParams,
  type VariantParams,
  type WaitOptions,
} from "./client.js";
export {
  ApiError,
  AuthError,
  BadRequestError,
  CleaveClientError,
  JobFailedError,
  JobTimeoutError,
  NotFoundError,
  OverloadedError,
  RequestTimeoutError,
  StreamError,
  TooLargeError,
  TransportError,
  errorFor,
  type ProblemDetails,
} from "./errors.js";
export {
  FRAME_KINDS,
  FRAMES_MEDIA_TYPE,
  FrameDecoder,
  encodeFrame,
  type Frame,
  type FrameKind,
} from "./frames.js";
export { Fragment, FractureStream, StreamState } from "./stream.js";
export type * from "./types.js";
export type { components, operations, paths } from "./openapi.js";
