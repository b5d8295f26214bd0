// Errors raised by the Cleave C++ client; each carries the server's RFC 9457 problem
// details when the server sent any.
#pragma once

#include <map>
#include <optional>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace cleave {

/// Base class of every error this client throws.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The service answered with a problem (`application/problem+json`, status >= 400).
class ApiError : public Error {
 public:
  ApiError(int status, nlohmann::json problem, std::map<std::string, std::string> headers = {});

  int status() const noexcept { return status_; }
  /// The problem's `type`, e.g. `urn:cleave:problem:not-found` ("about:blank" if absent).
  const std::string& type() const noexcept { return type_; }
  const std::string& title() const noexcept { return title_; }
  const std::string& detail() const noexcept { return detail_; }
  /// The whole problem object as the server sent it.
  const nlohmann::json& problem() const noexcept { return problem_; }
  /// Response headers, names in lower case.
  const std::map<std::string, std::string>& headers() const noexcept { return headers_; }
  /// The type without its `urn:cleave:problem:` prefix (`not-found`).
  std::string slug() const;
  /// `Retry-After` in seconds (503 while the service is busy or warming up), if sent.
  std::optional<double> retryAfter() const;

 private:
  int status_;
  nlohmann::json problem_;
  std::map<std::string, std::string> headers_;
  std::string type_, title_, detail_;
};

/// The fracture failed after the stream started (a FAIL frame), or the stream was cut
/// off or malformed. `problem()` holds the server's problem details when it sent any.
class StreamError : public Error {
 public:
  explicit StreamError(const std::string& message, nlohmann::json problem = nlohmann::json::object());
  const nlohmann::json& problem() const noexcept { return problem_; }

 private:
  nlohmann::json problem_;
};

/// Bytes that are not a well-formed frame stream (bad kind, oversized length, bad JSON).
class FrameError : public StreamError {
 public:
  using StreamError::StreamError;
};

/// The request could not be made or completed (connection refused, timeout, ...).
class TransportError : public Error {
 public:
  using Error::Error;
};

/// A background job (mesh preparation, variant build) failed; `problem()` says why.
class JobFailedError : public Error {
 public:
  explicit JobFailedError(nlohmann::json job);
  const nlohmann::json& job() const noexcept { return job_; }
  const nlohmann::json& problem() const noexcept { return problem_; }

 private:
  nlohmann::json job_;
  nlohmann::json problem_;
};

/// A job did not finish within the time the caller allowed.
class JobTimeoutError : public Error {
 public:
  using Error::Error;
};

}  // namespace cleave
