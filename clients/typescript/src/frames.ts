/**
 * Decoder of the `application/vnd.cleave.fragments` stream.
 *
 * Each frame: 4 ASCII bytes kind (`HEAD`, `FRAG`, `TAIL`, `FAIL`), u32 LE JSON length J,
 * u32 LE binary length B, then J bytes of UTF-8 JSON and B bytes of binary (a FRAG's GLB).
 * The decoder keeps the chunks it was fed and copies a frame out only once all of it has
 * arrived, so a long stream is never held whole.
 */

import { StreamError } from "./errors.js";

export const FRAMES_MEDIA_TYPE = "application/vnd.cleave.fragments";
export const PREFIX_SIZE = 12;
export const FRAME_KINDS = ["HEAD", "FRAG", "TAIL", "FAIL"] as const;
/** The largest JSON part the decoder accepts (as the server's own decoder). */
export const MAX_JSON = 64 * 1024 * 1024;

export type FrameKind = (typeof FRAME_KINDS)[number];

/** One decoded frame. */
export interface Frame {
  kind: FrameKind;
  meta: Record<string, unknown>;
  binary: Uint8Array;
}

const utf8 = new TextDecoder("utf-8", { fatal: true });
const encoder = new TextEncoder();

function isKind(kind: string): kind is FrameKind {
  return (FRAME_KINDS as readonly string[]).includes(kind);
}

/** Feed bytes as they arrive; get whole frames back. */
export class FrameDecoder {
  private chunks: Uint8Array[] = [];
  /** Bytes of `chunks[0]` already consumed. */
  private offset = 0;
  private size = 0;

  /** Frames completed by `data` (possibly none). */
  feed(data: Uint8Array): Frame[] {
    if (data.byteLength > 0) {
      this.chunks.push(data);
      this.size += data.byteLength;
    }
    const frames: Frame[] = [];
    while (this.size >= PREFIX_SIZE) {
      const prefix = this.peek(PREFIX_SIZE);
      const kind = String.fromCharCode(prefix[0]!, prefix[1]!, prefix[2]!, prefix[3]!);
      const view = new DataView(prefix.buffer, prefix.byteOffset, PREFIX_SIZE);
      const jsonLength = view.getUint32(4, true);
      const binaryLength = view.getUint32(8, true);
      if (!isKind(kind)) {
        throw new StreamError(`not a Cleave fragment stream (frame kind ${JSON.stringify(kind)})`);
      }
      if (jsonLength > MAX_JSON) {
        throw new StreamError(`malformed ${kind} frame: JSON part of ${jsonLength} bytes`);
      }
      if (this.size < PREFIX_SIZE + jsonLength + binaryLength) break;
      this.take(PREFIX_SIZE);
      const json = this.take(jsonLength);
      const binary = this.take(binaryLength);
      frames.push({ kind, meta: parseMeta(kind, json), binary });
    }
    return frames;
  }

  /** Bytes received that do not yet form a whole frame. */
  get pending(): number {
    return this.size;
  }

  /** The first `n` bytes (n <= size) without consuming them. */
  private peek(n: number): Uint8Array {
    const first = this.chunks[0]!;
    if (first.byteLength - this.offset >= n) return first.subarray(this.offset, this.offset + n);
    return this.copy(n, false);
  }

  /** Consume the first `n` bytes (n <= size) into a buffer of their own. */
  private take(n: number): Uint8Array {
    return this.copy(n, true);
  }

  private copy(n: number, consume: boolean): Uint8Array {
    const out = new Uint8Array(n);
    let filled = 0;
    let index = 0;
    let offset = this.offset;
    while (filled < n) {
      const chunk = this.chunks[index]!;
      const count = Math.min(chunk.byteLength - offset, n - filled);
      out.set(chunk.subarray(offset, offset + count), filled);
      filled += count;
      offset += count;
      if (offset === chunk.byteLength) {
        index += 1;
        offset = 0;
      }
    }
    if (consume) {
      this.chunks.splice(0, index);
      this.offset = offset;
      this.size -= n;
    }
    return out;
  }
}

function parseMeta(kind: FrameKind, json: Uint8Array): Record<string, unknown> {
  let meta: unknown;
  try {
    meta = JSON.parse(utf8.decode(json));
  } catch (error) {
    throw new StreamError(`malformed ${kind} frame: ${(error as Error).message}`);
  }
  if (meta === null || typeof meta !== "object" || Array.isArray(meta)) {
    throw new StreamError(`malformed ${kind} frame: its JSON part is not an object`);
  }
  return meta as Record<string, unknown>;
}

/** One encoded frame (for tests and fakes: the server is the one that writes them). */
export function encodeFrame(
  kind: FrameKind,
  meta: Record<string, unknown>,
  binary: Uint8Array = new Uint8Array(0),
): Uint8Array {
  const json = encoder.encode(JSON.stringify(meta));
  const out = new Uint8Array(PREFIX_SIZE + json.byteLength + binary.byteLength);
  const view = new DataView(out.buffer);
  for (let i = 0; i < 4; i += 1) out[i] = kind.charCodeAt(i);
  view.setUint32(4, json.byteLength, true);
  view.setUint32(8, binary.byteLength, true);
  out.set(json, PREFIX_SIZE);
  out.set(binary, PREFIX_SIZE + json.byteLength);
  return out;
}
