/** Errors thrown by the client; API errors carry the server's RFC 9457 problem details. */

import type { JobInfo } from "./types.js";

/** A problem object as the server sent it (`type`, `title`, `status`, `detail`, …). */
export type ProblemDetails = Record<string, unknown>;

/** Base class of every error this client throws. */
export class CleaveClientError extends Error {
  constructor(message: string, options?: { cause?: unknown }) {
    super(message, options);
    this.name = new.target.name;
  }
}

/** The service answered with a problem (`application/problem+json`). */
export class ApiError extends CleaveClientError {
  readonly status: number;
  readonly problem: ProblemDetails;
  readonly headers: Headers;
  readonly type: string;
  readonly title: string;
  readonly detail: string;

  constructor(status: number, problem: ProblemDetails, headers: Headers = new Headers()) {
    const title = text(problem["title"]);
    const detail = text(problem["detail"]);
    super(`${status} ${title}: ${detail}`);
    this.status = status;
    this.problem = problem;
    this.headers = headers;
    this.type = problem["type"] === undefined ? "about:blank" : text(problem["type"]);
    this.title = title;
    this.detail = detail;
  }

  /** The problem type without its `urn:cleave:problem:` prefix. */
  get slug(): string {
    return this.type.slice(this.type.lastIndexOf(":") + 1);
  }
}

/** 400 / 422: the request is malformed or refused (see `detail`). */
export class BadRequestError extends ApiError {}

/** 401: the API key is missing or wrong. */
export class AuthError extends ApiError {}

/** 404: unknown ID or path. */
export class NotFoundError extends ApiError {}

/** 413: body or mesh over the service limits. */
export class TooLargeError extends ApiError {}

/** 503: the service is busy or warming up; retry after `retryAfter` seconds. */
export class OverloadedError extends ApiError {
  /** Seconds to wait (`Retry-After`), if the service said. */
  get retryAfter(): number | null {
    const value = this.headers.get("retry-after");
    if (value === null || value.trim() === "") return null;
    const seconds = Number(value);
    return Number.isFinite(seconds) ? seconds : null;
  }
}

/**
 * The fracture failed after the stream started (a `FAIL` frame), or the stream was cut
 * off or malformed. `problem` holds the server's problem details when it sent any.
 */
export class StreamError extends CleaveClientError {
  readonly problem: ProblemDetails;

  constructor(message: string, problem?: ProblemDetails, options?: { cause?: unknown }) {
    super(message, options);
    this.problem = problem ?? {};
  }
}

/** A background job (mesh preparation, variant build) failed; `problem` says why. */
export class JobFailedError extends CleaveClientError {
  readonly job: JobInfo;
  readonly problem: ProblemDetails;

  constructor(job: JobInfo) {
    const problem: ProblemDetails = job.error ?? {};
    const detail = problem["detail"] === undefined ? "unknown error" : text(problem["detail"]);
    super(`job ${job.id} failed: ${detail}`);
    this.job = job;
    this.problem = problem;
  }
}

/** A background job did not finish within the time the caller allowed. */
export class JobTimeoutError extends CleaveClientError {}

/** A request (or a stream falling silent) took longer than its timeout. */
export class RequestTimeoutError extends CleaveClientError {}

/** The request never got an answer: connection refused, reset, DNS failure, … */
export class TransportError extends CleaveClientError {}

const BY_STATUS: Record<number, typeof ApiError> = {
  400: BadRequestError,
  401: AuthError,
  404: NotFoundError,
  413: TooLargeError,
  422: BadRequestError,
  503: OverloadedError,
};

/** The error for a problem response. */
export function errorFor(status: number, problem: ProblemDetails, headers?: Headers): ApiError {
  const Class = BY_STATUS[status] ?? ApiError;
  return new Class(status, problem, headers);
}

function text(value: unknown): string {
  if (value === undefined || value === null) return "";
  return typeof value === "string" ? value : JSON.stringify(value);
}
